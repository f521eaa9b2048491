#include "parallax/io/json_config.hpp"

#include <doctest/doctest.h>

#include <filesystem>
#include <string>

namespace fs = std::filesystem;
using namespace parallax;

namespace {
struct Optim {
    float lr = 3e-4f;
    double beta2 = 0.999;
    std::array<double, 2> betas{0.9, 0.999};
    template <class V>
    void fields(V& v) { v("lr", lr); v("beta2", beta2); v("betas", betas); }
};
struct Env {
    int n = 8;
    bool render = false;
    template <class V>
    void fields(V& v) { v("n", n); v("render", render); }
};
struct TrainConfig {
    std::string name = "run";
    std::uint64_t steps = 1000;
    int seed = -1;
    bool aux = true;
    std::vector<int> channels{32, 64};
    fs::path out = "runs/default";
    Optim optim;
    Env env;
    template <class V>
    void fields(V& v)
    {
        v("name", name); v("steps", steps); v("seed", seed); v("aux", aux);
        v("channels", channels); v("out", out); v("optim", optim); v("env", env);
    }
};

constexpr std::string_view defaults = R"({
    // embedded defaults: comments are allowed
    "name": "nav", "steps": 5000,
    "optim": {"lr": 1e-3}
})";

std::string error_of(auto&& f, std::string* id = nullptr)
{
    try {
        f();
    } catch (const io::Error& e) {
        if (id) *id = e.id();
        return e.what();
    }
    return "no error";
}

struct TempDir {
    fs::path path;
    TempDir() : path(fs::temp_directory_path() / ("parallax_json_config_test_" + std::to_string(::getpid()))) { fs::create_directories(path); }
    ~TempDir() { fs::remove_all(path); }
};
}  // namespace

TEST_CASE("json_config: embedded defaults override only what they name")
{
    const auto c = io::config_from_string<TrainConfig>(defaults);
    CHECK(c.name == "nav");
    CHECK(c.steps == 5000);
    CHECK(c.optim.lr == 1e-3f);
    CHECK(c.optim.beta2 == 0.999);  // missing keys keep the struct's defaults
    CHECK(c.seed == -1);
    CHECK(c.channels == std::vector<int>{32, 64});
    CHECK(c.env.n == 8);
}

TEST_CASE("json_config: wrong types and unknown keys are rejected by dotted path")
{
    std::string id;
    CHECK(error_of([] { io::config_from_string<TrainConfig>(R"({"optim": {"lr": "fast"}})"); }, &id) ==
          "[parallax.io.type] embedded config: optim.lr: expected a number, got a string (\"fast\")");
    CHECK(id == "type");
    CHECK(error_of([] { io::config_from_string<TrainConfig>(R"({"optim": {"lrr": 1}})"); }, &id) ==
          "[parallax.io.unknown_key] embedded config: unknown key 'optim.lrr' (did you mean 'optim.lr'?)");
    CHECK(id == "unknown_key");
    CHECK(error_of([] { io::config_from_string<TrainConfig>(R"({"zzzzzz": 1})"); }).find("known keys here: name steps seed") != std::string::npos);
    CHECK(error_of([] { io::config_from_string<TrainConfig>(R"({"steps": 1.5})"); }).find("steps: expected an integer, got a number (1.5)") != std::string::npos);
    CHECK(error_of([] { io::config_from_string<TrainConfig>(R"({"steps": -3})"); }).find("steps: expected an integer in [0, ") != std::string::npos);
    CHECK(error_of([] { io::config_from_string<TrainConfig>(R"({"seed": 1e12})"); }).find("seed: expected an integer in [-2147483648, 2147483647]") != std::string::npos);
    CHECK(error_of([] { io::config_from_string<TrainConfig>(R"({"aux": 1})"); }).find("aux: expected a boolean, got a number (1)") != std::string::npos);
    CHECK(error_of([] { io::config_from_string<TrainConfig>(R"({"channels": [1, "x"]})"); }).find("channels[1]: expected an integer, got a string") != std::string::npos);
    CHECK(error_of([] { io::config_from_string<TrainConfig>(R"({"optim": {"betas": [0.9]}})"); }).find("optim.betas: expected an array of 2 elements, got 1") != std::string::npos);
    CHECK(error_of([] { io::config_from_string<TrainConfig>(R"({"env": 3})"); }).find("env: expected an object, got a number (3)") != std::string::npos);
    CHECK(error_of([] { io::config_from_string<TrainConfig>(R"([1, 2])"); }).find("(top level): expected an object, got an array") != std::string::npos);
    CHECK(error_of([] { io::config_from_string<TrainConfig>(R"({"steps": 10,})"); }, &id).find("invalid JSON: ") != std::string::npos);
    CHECK(id == "format");
    // Integral doubles are accepted for integers (1e5 steps).
    CHECK(io::config_from_string<TrainConfig>(R"({"steps": 1e5})").steps == 100000);
}

TEST_CASE("json_config: the effective config round-trips through JSON and a file")
{
    TempDir dir;
    auto c = io::config_from_string<TrainConfig>(defaults);
    c.channels = {1, 2, 3};
    c.env.render = true;
    c.out = "runs/x";
    const auto j = io::to_json(c);
    CHECK(j.dump() ==
          R"({"name":"nav","steps":5000,"seed":-1,"aux":true,"channels":[1,2,3],"out":"runs/x",)"
          R"("optim":{"lr":0.001,"beta2":0.999,"betas":[0.9,0.999]},"env":{"n":8,"render":true}})");
    const fs::path p = dir.path / "effective.json";
    io::save_config(c, p);
    const auto back = io::load_config<TrainConfig>(p);
    CHECK(io::to_json(back) == j);

    std::string id;
    const std::string err = error_of([&] { io::load_config<TrainConfig>(dir.path / "missing.json"); }, &id);
    CHECK(id == "open");
    CHECK(err.find("missing.json") != std::string::npos);
    io::write_file_atomic(dir.path / "bad.json", std::string_view(R"({"env": {"n": "four"}})"));
    CHECK(error_of([&] { io::load_config<TrainConfig>(dir.path / "bad.json"); }) ==
          "[parallax.io.type] " + (dir.path / "bad.json").string() + ": env.n: expected an integer, got a string (\"four\")");
}

TEST_CASE("json_config: command-line overrides use the same schema")
{
    TempDir dir;
    io::write_file_atomic(dir.path / "c.json", std::string_view(R"({"steps": 7, "env": {"n": 2}})"));
    const std::string cfg_path = (dir.path / "c.json").string();
    auto c = io::config_from_string<TrainConfig>(defaults);
    const char* argv[] = {"prog", "--optim.lr=1e-4", "--steps", "100", "--name", "my run", "--env.render", "data_dir",
                          "--channels=[8,16]", "--config", cfg_path.c_str(), "--aux=false", "--", "--not-an-option"};
    const auto cl = io::apply_command_line(c, static_cast<int>(std::size(argv)), argv);
    CHECK(c.optim.lr == 1e-4f);
    CHECK(c.steps == 100);        // the override wins over the --config file, wherever it appears
    CHECK(c.env.n == 2);          // from the file
    CHECK(c.name == "my run");    // strings need no quotes
    CHECK(c.env.render == true);  // a bool flag alone means true
    CHECK(c.aux == false);
    CHECK(c.channels == std::vector<int>{8, 16});
    CHECK(cl.positional == std::vector<std::string>{"data_dir", "--not-an-option"});
    CHECK(!cl.help);

    std::string id;
    auto run = [&](std::vector<const char*> a) {
        a.insert(a.begin(), "prog");
        return error_of([&] { io::apply_command_line(c, static_cast<int>(a.size()), a.data()); }, &id);
    };
    CHECK(run({"--optim.lrr=1"}) == "[parallax.io.unknown_key] command line: unknown key 'optim.lrr' (did you mean 'optim.lr'?)");
    CHECK(run({"--optim.lr=abc"}) == "[parallax.io.type] command line: optim.lr: expected a number, got a string (\"abc\")");
    CHECK(run({"--steps.x=1"}).find("unknown key 'steps.x'") != std::string::npos);
    CHECK(run({"--steps"}).find("option '--steps' needs a value") != std::string::npos);
    CHECK(id == "format");
    CHECK(run({"--help"}) == "no error");
}

TEST_CASE("options_help: every leaf option with its current value, dotted, in declaration order")
{
    auto c = io::config_from_string<TrainConfig>(defaults);
    c.name = "";
    // Values padded to the longest option (25 characters) plus two spaces.
    const std::string expected =
        "  --name=\"\"                  (string)\n"
        "  --steps=5000               (integer)\n"
        "  --seed=-1                  (integer)\n"
        "  --aux=true                 (bool)\n"
        "  --channels=[32,64]         (array)\n"
        "  --out=runs/default         (path)\n"
        "  --optim.lr=0.001           (number)\n"
        "  --optim.beta2=0.999        (number)\n"
        "  --optim.betas=[0.9,0.999]  (array)\n"
        "  --env.n=8                  (integer)\n"
        "  --env.render=false         (bool)\n";
    CHECK(io::options_help(c) == expected);
}

// Regressions (issue 18): every nlohmann exception becomes io::Error naming the file; numbers are
// range-checked before conversion; nesting is bounded while the value is built.
TEST_CASE("json_config: hostile numbers and nesting are io::Errors that name the file")
{
    TempDir dir;
    std::string id;
    const fs::path huge = dir.path / "huge.json";
    io::write_file_atomic(huge, std::string_view(R"({"optim": {"beta2": 1e400}})"));  // past double: nlohmann's out_of_range
    const std::string err = error_of([&] { io::load_config<TrainConfig>(huge); }, &id);
    CHECK(id == "format");
    CHECK(err.find(huge.string() + ": invalid JSON: number overflow") != std::string::npos);
    CHECK(error_of([] { io::config_from_string<TrainConfig>(R"({"optim": {"lr": 1e300}})"); }, &id).find("optim.lr: 1e+300 is out of range for a float") !=
          std::string::npos);
    CHECK(id == "type");
    CHECK(error_of([] { io::config_from_string<TrainConfig>(R"({"steps": 1e30})"); }).find("steps: expected an integer in [0, 18446744073709551615]") !=
          std::string::npos);
    CHECK(error_of([] { io::config_from_string<TrainConfig>(R"({"steps": 18446744073709551616})"); }).find("steps: expected an integer in [0, ") !=
          std::string::npos);  // 2^64: a double exactly one past the range
    auto c = io::config_from_string<TrainConfig>(R"({"steps": 9007199254740992.0, "seed": -2147483648})");
    CHECK(c.steps == 9007199254740992u);  // 2^53 as a double is exact
    CHECK(c.seed == -2147483648);
    const std::string deep = "{\"channels\": " + std::string(100, '[') + std::string(100, ']') + "}";
    CHECK(error_of([&] { io::config_from_string<TrainConfig>(deep, "deep.json"); }, &id).find("deep.json: JSON nested more than 64 levels deep") != std::string::npos);
    CHECK(id == "format");
}

// Regression: nlohmann's own builder finds every key of an ordered object by linear search, so a
// read_json of one object of n keys took n^2/2 comparisons (300,000 keys, 3.6 MB: over a minute; the
// 256 MB read_json accepts: days). The timeout is a hang guard far above the linear parse's time.
TEST_CASE("json_config: an object of 300,000 keys reads in order, a repeated key keeps its place and its last value" * doctest::timeout(30))
{
    TempDir dir;
    const fs::path wide = dir.path / "wide.json";
    std::string text = "{";
    for (int i = 0; i < 300000; ++i) text += "\"k" + std::to_string(i) + "\": " + std::to_string(i) + ", ";
    text += R"("k7": "again", "last": true})";
    io::write_file_atomic(wide, std::string_view(text));
    const io::Json j = io::read_json(wide);
    REQUIRE(j.size() == 300001);
    const auto& members = j.get_ref<const io::Json::object_t&>();  // a vector of (key, value), in file order
    CHECK(members.front().first == "k0");
    CHECK(members.begin()[299999].first == "k299999");
    CHECK(members.begin()[7].first == "k7");      // the first place,
    CHECK(members.begin()[7].second == "again");  // the last value
    CHECK(members.back().first == "last");
    CHECK(j.at("k123456") == 123456);
}

// The depth bound is counted by the parser, so a quote inside a comment (which a scan of the raw text
// would take for the start of a string) cannot hide nesting; 64 levels read, 65 do not.
TEST_CASE("json_config: the nesting bound holds exactly, and through comments")
{
    TempDir dir;
    const fs::path f = dir.path / "nest.json";
    auto nested = [](int levels) { return std::string(std::size_t(levels), '[') + std::string(std::size_t(levels), ']'); };
    io::write_file_atomic(f, std::string_view("{\"a\": " + nested(63) + "}"));  // 64 levels with the object
    CHECK(io::read_json(f).at("a").is_array());
    io::write_file_atomic(f, std::string_view("{\"a\": " + nested(64) + "}"));
    std::string id;
    CHECK(error_of([&] { (void)io::read_json(f); }, &id).find(f.string() + ": JSON nested more than 64 levels deep") != std::string::npos);
    CHECK(id == "format");
    const std::string commented = "// a 5\" screen\n{\"channels\": " + nested(100000) + "}";
    CHECK(error_of([&] { io::config_from_string<TrainConfig>(commented, "c.json"); }, &id).find("c.json: JSON nested more than 64 levels deep") != std::string::npos);
    CHECK(id == "format");
}

TEST_CASE("json_config: check_config names the key and the rule")
{
    std::string id;
    CHECK(error_of([] { io::check_config(true, "steps", "must be > 0"); }) == "no error");
    CHECK(error_of([] { io::check_config(false, "eval_every", "must be > 0"); }, &id) == "[parallax.io.value] config: eval_every must be > 0");
    CHECK(id == "value");
}

// Regression (fuzz, tests/fuzz/regressions/json_config): a string override is taken verbatim, and
// invalid UTF-8 there made to_json(cfg).dump() (save_config) throw nlohmann's type_error.
TEST_CASE("json_config: string overrides must be valid UTF-8")
{
    auto c = io::config_from_string<TrainConfig>(defaults);
    std::string id;
    for (const char* bad : {"\xff", "ab\xc3", "\xc0\xaf", "\xed\xa0\x80", "\xf4\x90\x80\x80"}) {  // stray, cut, overlong, surrogate, > U+10FFFF
        INFO(bad);
        CHECK(error_of([&] { io::apply_override(c, "name", bad); }, &id) == "[parallax.io.type] command line: name: the value is not valid UTF-8");
        CHECK(id == "type");
    }
    io::apply_override(c, "out", "runs/\xc3\xa9t\xc3\xa9 \xe2\x82\xac \xf0\x9f\x9a\x81");  // é, €, a 4-byte emoji
    CHECK(c.out == fs::path("runs/\xc3\xa9t\xc3\xa9 \xe2\x82\xac \xf0\x9f\x9a\x81"));
    CHECK(io::to_json(c).dump().find("runs/") != std::string::npos);
}
