#include "parallax/io/atomic_file.hpp"

#include "parallax/io/read_file.hpp"

#include <doctest/doctest.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>

#include <sys/resource.h>

namespace fs = std::filesystem;
using parallax::io::AtomicFile;

namespace {
struct TempDir {
    fs::path path;
    TempDir() : path(fs::temp_directory_path() / ("parallax_atomic_test_" + std::to_string(::getpid()))) { fs::create_directories(path); }
    ~TempDir() { fs::remove_all(path); }
    std::size_t entries() const { return static_cast<std::size_t>(std::distance(fs::directory_iterator(path), fs::directory_iterator())); }
};
std::string slurp(const fs::path& p)
{
    auto v = parallax::io::read_file(p);
    return std::string(v.begin(), v.end());
}
}  // namespace

TEST_CASE("AtomicFile: commit replaces the target and leaves no temporary")
{
    TempDir dir;
    const fs::path target = dir.path / "out.txt";
    parallax::io::write_file_atomic(target, std::string_view("old contents"));
    CHECK(slurp(target) == "old contents");
    {
        AtomicFile f(target);
        CHECK(fs::exists(f.temp_path()));
        CHECK(fs::path(f.temp_path()).parent_path() == dir.path);  // same directory: rename stays atomic
        // More than one internal buffer's worth, so the streambuf drains several times.
        std::string big(200000, 'x');
        for (std::size_t i = 0; i < big.size(); ++i) big[i] = static_cast<char>('a' + i % 26);
        f.stream() << big;
        CHECK(slurp(target) == "old contents");  // readers still see the old file before commit
        f.commit();
        CHECK(slurp(target) == big);
    }
    CHECK(dir.entries() == 1);
}

TEST_CASE("AtomicFile: no commit or a throwing writer leaves the target untouched")
{
    TempDir dir;
    const fs::path target = dir.path / "state.bin";
    parallax::io::write_file_atomic(target, std::string_view("v1"));
    {
        AtomicFile f(target);
        f.stream() << "half written";
    }  // destroyed without commit
    CHECK(slurp(target) == "v1");
    CHECK(dir.entries() == 1);

    CHECK_THROWS_AS(parallax::io::write_file_atomic(target, [](std::ostream& os) {
        os << "partial";
        throw std::runtime_error("writer failed");
    }), std::runtime_error);
    CHECK(slurp(target) == "v1");
    CHECK(dir.entries() == 1);

    // A fresh target that never got committed does not appear at all.
    { AtomicFile f(dir.path / "never.bin"); f.stream() << "x"; }
    CHECK(!fs::exists(dir.path / "never.bin"));
    CHECK(dir.entries() == 1);
}

TEST_CASE("AtomicFile: failures are reported with the file name")
{
    TempDir dir;
    const fs::path missing_dir = dir.path / "no" / "such" / "dir" / "f.txt";
    try {
        AtomicFile f(missing_dir);
        FAIL("opening in a missing directory must throw");
    } catch (const parallax::io::Error& e) {
        CHECK(e.id() == "open");
        CHECK(e.file() == missing_dir.string());
    }

    // Renaming onto a non-empty directory fails: the error names the target, the temporary is gone.
    fs::create_directories(dir.path / "occupied" / "child");
    {
        AtomicFile f(dir.path / "occupied");
        f.stream() << "data";
        CHECK_THROWS_WITH_AS(f.commit(), doctest::Contains("cannot rename"), parallax::io::Error);
        CHECK(!fs::exists(f.temp_path()));
    }
    CHECK(dir.entries() == 1);

    // A write that fails half way (file size limit, like a full disk) keeps the old contents.
    const fs::path target = dir.path / "big.bin";
    parallax::io::write_file_atomic(target, std::string_view("safe"));
    std::signal(SIGXFSZ, SIG_IGN);
    ::rlimit old{};
    ::getrlimit(RLIMIT_FSIZE, &old);
    ::rlimit small = old;
    small.rlim_cur = 100000;
    REQUIRE(::setrlimit(RLIMIT_FSIZE, &small) == 0);
    bool threw = false;
    try {
        AtomicFile f(target);
        f.stream() << std::string(300000, 'z');
        f.commit();
    } catch (const parallax::io::Error& e) {
        threw = true;
        CHECK(e.id() == "write");
        CHECK(e.file() == target.string());
    }
    ::setrlimit(RLIMIT_FSIZE, &old);
    CHECK(threw);
    CHECK(slurp(target) == "safe");
    CHECK(dir.entries() == 2);
}

TEST_CASE("read_file: missing files and directories are rejected")
{
    TempDir dir;
    CHECK_THROWS_WITH_AS(parallax::io::read_file(dir.path / "nope"), doctest::Contains("[parallax.io.open]"), parallax::io::Error);
    CHECK_THROWS_WITH_AS(parallax::io::read_file(dir.path), doctest::Contains("not a regular file"), parallax::io::Error);
    parallax::io::write_file_atomic(dir.path / "ten", std::string_view("0123456789"));
    CHECK_THROWS_WITH_AS(parallax::io::read_file(dir.path / "ten", 5), doctest::Contains("larger than the limit"), parallax::io::Error);
    CHECK(slurp(dir.path / "ten") == "0123456789");
}

// Regression (issue 18): a write killed by SIGKILL leaves "<name>.tmp-<pid>-<n>" behind; the next
// process that writes into that directory removes it, and only it.
TEST_CASE("AtomicFile: stale temporaries of dead writers are swept, live ones kept")
{
    const fs::path dir = fs::temp_directory_path() / ("parallax_atomic_sweep_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    auto touch = [&](const std::string& name) { std::ofstream(dir / name) << "partial"; };
    // pid_max is at most 2^22 on Linux, so these writers cannot be alive.
    touch("ckpt.bin.tmp-2147483000-0");
    touch("log.jsonl.tmp-2147483001-17");
    const std::string live = "ckpt.bin.tmp-" + std::to_string(::getppid()) + "-0";  // the parent is running
    const std::string own = "ckpt.bin.tmp-" + std::to_string(::getpid()) + "-99";   // this process: a write in progress
    touch(live);
    touch(own);
    touch("notes.tmp-12x-0");    // not the AtomicFile pattern
    touch("data.tmp-2147483002");  // no counter: not ours either
    parallax::io::write_file_atomic(dir / "ckpt.bin", std::string_view("new"));
    CHECK(!fs::exists(dir / "ckpt.bin.tmp-2147483000-0"));
    CHECK(!fs::exists(dir / "log.jsonl.tmp-2147483001-17"));  // any target's, in the same directory
    CHECK(fs::exists(dir / live));
    CHECK(fs::exists(dir / own));
    CHECK(fs::exists(dir / "notes.tmp-12x-0"));
    CHECK(fs::exists(dir / "data.tmp-2147483002"));
    CHECK(slurp(dir / "ckpt.bin") == "new");
    // Swept once per directory per process; the explicit call sweeps again.
    touch("ckpt.bin.tmp-2147483003-1");
    parallax::io::write_file_atomic(dir / "ckpt.bin", std::string_view("newer"));
    CHECK(fs::exists(dir / "ckpt.bin.tmp-2147483003-1"));
    CHECK(parallax::io::remove_stale_temporaries(dir) == 1);
    CHECK(!fs::exists(dir / "ckpt.bin.tmp-2147483003-1"));
    fs::remove_all(dir);
}
