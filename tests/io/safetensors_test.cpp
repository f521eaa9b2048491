#include "parallax/io/safetensors.hpp"

#include <doctest/doctest.h>

#include <filesystem>
#include <string>

namespace fs = std::filesystem;
using namespace parallax;

namespace {
// The tensors of scripts/make_golden_safetensors.py's torch model, with the conv kernel OHWI as in parallax.
template <class T, std::size_t FcOut = 2>
struct Mock {
    Param<Shape<3, 3, 3, 2>, T> conv_w;  // (O, KH, KW, I)
    Param<Shape<3>, T> conv_b;
    Param<Shape<FcOut, 4>, T> fc_w;      // (Out, In)
    Param<Shape<FcOut>, T> fc_b;
    Tensor<Shape<2>, T> mean{1}, var{1};
    template <class F>
    void visit_parameters(F&& f) { f("conv.weight", conv_w); f("conv.bias", conv_b); f("fc.weight", fc_w); f("fc.bias", fc_b); }
    template <class F>
    void visit_buffers(F&& f) { f("bn.running_mean", mean); f("bn.running_var", var); }
};
template <class T>
struct WithExtra : Mock<T> {
    Param<Shape<2>, T> more;
    template <class F>
    void visit_parameters(F&& f) { Mock<T>::visit_parameters(f); f("fc2.weight", more); }
};

struct TempDir {
    fs::path path;
    TempDir() : path(fs::temp_directory_path() / ("parallax_safetensors_test_" + std::to_string(::getpid()))) { fs::create_directories(path); }
    ~TempDir() { fs::remove_all(path); }
};
const fs::path golden = fs::path(PARALLAX_TEST_DATA_DIR) / "golden_torch.safetensors";

template <class M>
void check_golden_values(M& m)
{
    for (std::size_t o = 0; o < 3; ++o)
        for (std::size_t h = 0; h < 3; ++h)
            for (std::size_t w = 0; w < 3; ++w)
                for (std::size_t i = 0; i < 2; ++i) CHECK(m.conv_w.value(0, o, h, w, i) == 1000.0 * o + 100.0 * i + 10.0 * h + w);
    for (std::size_t o = 0; o < 3; ++o) CHECK(m.conv_b.value[o] == -static_cast<double>(o));
    for (std::size_t k = 0; k < 8; ++k) CHECK(m.fc_w.value[k] == 0.5 * k);
    CHECK(m.fc_b.value[1] == 1.25);
    CHECK(m.mean[1] == 2.0);
    CHECK(m.var[1] == 4.0);
}

std::string error_id(const fs::path& p)
{
    try {
        (void)io::read_safetensors(p);
    } catch (const io::Error& e) {
        CHECK(e.file() == p.string());
        return e.id();
    }
    return "none";
}

// A file with a given header text and `data` bytes of zeros.
void make_file(const fs::path& p, std::string header, std::size_t data, std::uint64_t claimed = 0)
{
    std::string f(8, '\0');
    const std::uint64_t n = claimed ? claimed : header.size();
    std::memcpy(f.data(), &n, 8);
    f += header;
    f += std::string(data, '\0');
    io::write_file_atomic(p, std::string_view(f));
}
}  // namespace

TEST_CASE("safetensors: reads the file PyTorch's state_dict produced")
{
    const auto st = io::read_safetensors(golden);
    CHECK(st.metadata.at("format") == "pt");
    REQUIRE(st.tensors.size() == 8);
    const auto& w = st.tensors.at("conv.weight");
    CHECK(w.dtype == "F32");
    CHECK(w.shape == std::vector<std::uint64_t>{3, 2, 3, 3});  // OIHW in the file
    const auto v = w.values<float>();
    CHECK(v[((1 * 2 + 1) * 3 + 2) * 3 + 0] == 1120.f);          // o=1, i=1, h=2, w=0
    const auto& nbt = st.tensors.at("bn.num_batches_tracked");
    CHECK(nbt.dtype == "I64");
    CHECK(nbt.shape.empty());
    CHECK(nbt.values<std::int64_t>() == std::vector<std::int64_t>{7});
    const auto& f64 = st.tensors.at("extra.f64");
    CHECK(f64.dtype == "F64");
    CHECK(f64.values<double>() == std::vector<double>{0, 0.125, 0.25, 0.375, 0.5, 0.625});
}

TEST_CASE("safetensors: import into a net permutes conv kernels and reports names")
{
    Mock<float> m;
    const auto rep = io::load_safetensors(golden, m, /*strict=*/false);
    check_golden_values(m);
    CHECK(rep.loaded.size() == 6);
    CHECK(rep.missing.empty());
    CHECK(rep.unexpected == std::vector<std::string>{"bn.num_batches_tracked", "extra.f64"});
    CHECK(!rep.complete());

    Mock<double> d;  // F32 in the file converts to a double net
    io::load_safetensors(golden, d, false);
    check_golden_values(d);

    Mock<float> strict;
    try {
        io::load_safetensors(golden, strict);
        FAIL("strict import of a file with extra tensors must throw");
    } catch (const io::Error& e) {
        CHECK(e.id() == "unexpected");
        CHECK(std::string(e.what()).find("'bn.num_batches_tracked', 'extra.f64' are not in the model") != std::string::npos);
    }
    CHECK(strict.fc_w.value[1] == 0.f);  // nothing was written

    WithExtra<float> extra;
    CHECK_THROWS_WITH_AS(io::load_safetensors(golden, extra), doctest::Contains("[parallax.io.missing]"), io::Error);
    CHECK(io::load_safetensors(golden, extra, false).missing == std::vector<std::string>{"fc2.weight"});

    Mock<float, 3> wider;
    CHECK_THROWS_WITH_AS(io::load_safetensors(golden, wider, false),
                         doctest::Contains("'fc.weight' is (2, 4) in the file, (3, 4) in the model; 'fc.bias' is (2) in the file, (3) in the model"), io::Error);
    CHECK(wider.conv_w.value[1] == 0.f);  // checked before anything is written

    auto st = io::read_safetensors(golden);
    st.tensors["fc.bias"] = io::SafeTensor::from<std::int64_t>({2}, std::vector<std::int64_t>{1, 2}.data(), 2);
    CHECK_THROWS_WITH_AS(io::from_safetensors(m, st, "memory", false), doctest::Contains("'fc.bias' is I64"), io::Error);
}

TEST_CASE("safetensors: export writes PyTorch's layout and reads back")
{
    TempDir dir;
    Mock<float> m;
    io::load_safetensors(golden, m, false);
    const fs::path p = dir.path / "out.safetensors";
    io::save_safetensors(p, m, {{"step", "10"}});
    const auto bytes = io::read_file(p);
    std::uint64_t n;
    std::memcpy(&n, bytes.data(), 8);
    CHECK((8 + n) % 8 == 0);  // data starts aligned, as the reference writer does it

    const auto st = io::read_safetensors(p);
    CHECK(st.metadata.at("step") == "10");
    CHECK(st.tensors.size() == 6);
    const auto golden_st = io::read_safetensors(golden);
    for (const auto& entry : st.tensors) {  // not a structured binding: Clang 14 cannot capture one in INFO
        const std::string& name = entry.first;
        INFO(name);
        CHECK(entry.second.shape == golden_st.tensors.at(name).shape);  // OIHW again
        CHECK(entry.second.data == golden_st.tensors.at(name).data);    // byte-identical to what torch wrote
    }
    Mock<float> back;
    CHECK(io::load_safetensors(p, back).complete());
    check_golden_values(back);
}

TEST_CASE("safetensors: damaged and inconsistent files are rejected")
{
    TempDir dir;
    const auto good = io::read_file(golden);
    std::uint64_t n;
    std::memcpy(&n, good.data(), 8);
    const fs::path bad = dir.path / "bad.safetensors";

    CHECK(error_id(dir.path / "missing.safetensors") == "open");
    for (std::size_t cut : {std::size_t{0}, std::size_t{5}, std::size_t{8}, std::size_t{100}, static_cast<std::size_t>(8 + n),
                            static_cast<std::size_t>(8 + n + 50), good.size() - 1}) {
        io::write_file_atomic(bad, std::string_view(good.data(), cut));
        INFO("cut at " << cut);
        CHECK(error_id(bad) == "truncated");
    }
    auto longer = good;
    longer.push_back('\0');
    io::write_file_atomic(bad, std::string_view(longer.data(), longer.size()));
    CHECK(error_id(bad) == "format");  // bytes after the last tensor

    make_file(bad, "{}", 0, std::uint64_t{1} << 40);
    CHECK(error_id(bad) == "format");  // header length past the 100 MB bound
    make_file(bad, "[1, 2]", 0);
    CHECK(error_id(bad) == "format");
    make_file(bad, R"({"a": {"dtype": "F32", "shape": [2], "data_offsets": [0, 8]})", 8);
    CHECK(error_id(bad) == "format");  // not valid JSON (missing brace)
    make_file(bad, R"({"a": {"dtype": "F32", "shape": [2], "data_offsets": [0, 8]}})", 8);
    CHECK(error_id(bad) == "none");
    make_file(bad, R"({"a": {"dtype": "F32", "shape": [3], "data_offsets": [0, 8]}})", 8);
    CHECK(error_id(bad) == "format");  // size does not match shape
    make_file(bad, R"({"a": {"dtype": "F32", "shape": [-2], "data_offsets": [0, 8]}})", 8);
    CHECK(error_id(bad) == "type");  // io::detail::json_integer's id, as for configs
    make_file(bad, R"({"a": {"dtype": "Q7", "shape": [2], "data_offsets": [0, 8]}})", 8);
    CHECK(error_id(bad) == "format");
    make_file(bad, R"({"a": {"dtype": "F32", "shape": [2], "data_offsets": [8, 0]}})", 8);
    CHECK(error_id(bad) == "format");
    make_file(bad, R"({"a": {"dtype": "F32", "shape": [2], "data_offsets": [0, 8]}, "b": {"dtype": "F32", "shape": [2], "data_offsets": [4, 12]}})", 12);
    CHECK(error_id(bad) == "format");  // overlap
    make_file(bad, R"({"a": {"dtype": "F32", "shape": [2], "data_offsets": [4, 12]}})", 12);
    CHECK(error_id(bad) == "format");  // hole
    make_file(bad, R"({"a": {"dtype": "F32", "shape": [2], "data_offsets": [0, 8]}})", 4);
    CHECK(error_id(bad) == "truncated");
    make_file(bad, R"({"__metadata__": {"k": 1}})", 0);
    CHECK(error_id(bad) == "format");
    make_file(bad, R"({"a": {"dtype": "F32", "shape": [2]}})", 8);
    CHECK(error_id(bad) == "format");
    make_file(bad, R"({"a": {"dtype": "F32", "shape": [4294967296, 4294967296], "data_offsets": [0, 0]}})", 0);
    CHECK(error_id(bad) == "format");  // the element count overflows 64 bits
    try {
        make_file(bad, R"({"a": {"dtype": "F32", "shape": [2], "data_offsets": [0, 8]}, "b": {"dtype": "F32", "shape": [2], "data_offsets": [4, 12]}})", 12);
        (void)io::read_safetensors(bad);
    } catch (const io::Error& e) {
        CHECK(std::string(e.what()).find("tensors 'a' and 'b' overlap") != std::string::npos);
    }
}

// Regressions (issue 18): a deeply nested shape overflowed the stack while the error message
// dump()ed it; integers read from the header are range-checked, never converted blindly.
TEST_CASE("safetensors: nesting is bounded while parsing, integers are range-checked")
{
    TempDir dir;
    const fs::path bad = dir.path / "bad.safetensors";
    std::string deep = R"({"a": {"dtype": "F32", "shape": [)" + std::string(100000, '[') + std::string(100000, ']') + R"(], "data_offsets": [0, 0]}})";
    make_file(bad, deep, 0);
    try {
        (void)io::read_safetensors(bad);
        FAIL("a header nested 100k levels deep was accepted");
    } catch (const io::Error& e) {
        CHECK(e.id() == "format");
        CHECK(std::string(e.what()).find("JSON nested more than 64 levels deep") != std::string::npos);
        CHECK(std::string(e.what()).size() < 300);  // the value is never printed whole
    }
    // A nested shape entry within the depth bound: named, not printed.
    make_file(bad, R"({"a": {"dtype": "F32", "shape": [[[2]]], "data_offsets": [0, 8]}})", 8);
    try {
        (void)io::read_safetensors(bad);
        FAIL("a nested shape entry was accepted");
    } catch (const io::Error& e) {
        CHECK(std::string(e.what()).find("tensor 'a': shape entry: expected an integer, got an array of 1") != std::string::npos);
    }
    make_file(bad, R"({"a": {"dtype": "F32", "shape": [2], "data_offsets": [0, 1e30]}})", 8);
    CHECK(error_id(bad) == "type");  // 1e30 does not fit in 64 bits: rejected before any conversion
    make_file(bad, R"({"a": {"dtype": "F32", "shape": [2.0], "data_offsets": [0.0, 8]}})", 8);
    CHECK(error_id(bad) == "none");  // integral doubles are integers, as in configs
    make_file(bad, R"({"a": {"dtype": "F32", "shape": [2], "data_offsets": [0, 1e400]}})", 8);
    CHECK(error_id(bad) == "format");  // out of double range: nlohmann's out_of_range becomes io::Error
}
