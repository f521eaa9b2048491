// parallax/io/atomic_file.hpp: write a file so readers see the old version or the whole new one.
//
// The bytes go to a temporary file in the target's directory ("<name>.tmp-<pid>-<n>"); commit()
// flushes, fsyncs, renames it over the target (atomic on POSIX within one file system) and fsyncs
// the directory. If commit() is never reached (an exception, a crash) the temporary is removed
// and the target is untouched. Every parallax writer goes through here. A kill -9 mid-write cannot
// remove its temporary, so the first AtomicFile a process opens in a directory first sweeps that
// directory of temporaries whose writer process is gone (remove_stale_temporaries); those of live
// processes, and of this one, are never touched.
//   parallax::io::AtomicFile f("run/config.json"); f.stream() << text; f.commit();
//   parallax::io::write_file_atomic("run/blob.bin", bytes);   // the same, for a buffer in memory
#pragma once

#include "parallax/io/error.hpp"

#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <ostream>
#include <set>
#include <span>
#include <streambuf>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

namespace parallax::io {

namespace detail {

inline std::string errno_text(int err) { return std::error_code(err, std::generic_category()).message(); }

// A write-only streambuf over a POSIX descriptor: std::ofstream cannot fsync, and a checkpoint
// should not need to be built in memory first. The first failing write keeps its errno.
class FdStreamBuf : public std::streambuf {
public:
    FdStreamBuf() : buffer_(std::size_t{1} << 16) { setp(buffer_.data(), buffer_.data() + buffer_.size()); }
    void attach(int fd) noexcept { fd_ = fd; }
    int error() const noexcept { return error_; }

    // Writes the buffered bytes; false (and error() set) if the descriptor refused them.
    bool drain() noexcept
    {
        const char* p = pbase();
        std::size_t left = static_cast<std::size_t>(pptr() - pbase());
        while (left > 0 && error_ == 0) {
            const ::ssize_t n = ::write(fd_, p, left);
            if (n < 0) {
                if (errno == EINTR) continue;
                error_ = errno;
                break;
            }
            p += n;
            left -= static_cast<std::size_t>(n);
        }
        setp(buffer_.data(), buffer_.data() + buffer_.size());
        return error_ == 0;
    }

protected:
    int_type overflow(int_type ch) override
    {
        if (!drain()) return traits_type::eof();
        if (!traits_type::eq_int_type(ch, traits_type::eof())) {
            *pptr() = traits_type::to_char_type(ch);
            pbump(1);
        }
        return traits_type::not_eof(ch);
    }
    int sync() override { return drain() ? 0 : -1; }

private:
    std::vector<char> buffer_;
    int fd_ = -1;
    int error_ = 0;
};

inline std::atomic<unsigned long>& temp_counter()
{
    static std::atomic<unsigned long> n{0};
    return n;
}

// The writer's pid if `name` is an AtomicFile temporary ("<target>.tmp-<pid>-<n>"), else 0.
inline long temp_owner(std::string_view name) noexcept
{
    const auto at = name.rfind(".tmp-");
    if (at == std::string_view::npos || at == 0) return 0;
    const std::string_view rest = name.substr(at + 5);
    const auto dash = rest.find('-');
    if (dash == 0 || dash == std::string_view::npos || dash > 10 || dash + 1 == rest.size()) return 0;
    const std::string_view pid = rest.substr(0, dash), n = rest.substr(dash + 1);
    if (pid.find_first_not_of("0123456789") != std::string_view::npos || n.find_first_not_of("0123456789") != std::string_view::npos) return 0;
    long v = 0;
    for (const char c : pid) v = v * 10 + (c - '0');
    return v <= 0x7FFFFFFF ? v : 0;  // a pid_t; a larger number cast to it could turn negative (a process group)
}

}  // namespace detail

// Deletes the AtomicFile temporaries in `dir` left by processes that no longer run (killed during a
// write) and returns how many. A temporary of a live process (kill(pid, 0) succeeds or says EPERM)
// or of this process is a write in progress and stays. Best effort: errors leave files in place.
inline std::size_t remove_stale_temporaries(const std::filesystem::path& dir) noexcept
{
    std::size_t removed = 0;
    std::error_code ec;
    const long self = static_cast<long>(::getpid());
    for (std::filesystem::directory_iterator it(dir.empty() ? "." : dir, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string name = it->path().filename().string();
        const long pid = detail::temp_owner(name);
        if (pid <= 0 || pid == self) continue;
        if (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;
        std::error_code rm;
        if (it->is_regular_file(rm) && std::filesystem::remove(it->path(), rm)) ++removed;
    }
    return removed;
}

namespace detail {

// Sweeps each directory once per process: a dataset folder of 20k PNGs is listed once, not per file.
inline void sweep_stale_temporaries_once(const std::filesystem::path& dir)
{
    static std::mutex mutex;
    static std::set<std::string> swept;  // process-wide by nature: "this process has looked here"
    std::error_code ec;
    std::string key = std::filesystem::absolute(dir.empty() ? "." : dir, ec).lexically_normal().string();
    if (ec) key = dir.string();
    {
        const std::lock_guard<std::mutex> lock(mutex);
        if (!swept.insert(key).second) return;
    }
    remove_stale_temporaries(dir);
}

}  // namespace detail

class AtomicFile {
public:
    explicit AtomicFile(std::filesystem::path target) : target_(std::move(target)), os_(&buf_)
    {
        const std::string base = target_.string();
        if (target_.filename().empty()) throw Error("open", base, "not a file name");
        detail::sweep_stale_temporaries_once(target_.parent_path());
        // O_EXCL on a fresh name: two writers of the same target never share a temporary.
        for (int attempt = 0; attempt < 100; ++attempt) {
            temp_ = base + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(detail::temp_counter()++);
            fd_ = ::open(temp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
            if (fd_ >= 0) break;
            if (errno != EEXIST) throw Error("open", base, "cannot create a temporary file: " + detail::errno_text(errno));
        }
        if (fd_ < 0) throw Error("open", base, "cannot find a free temporary file name");
        buf_.attach(fd_);
    }
    AtomicFile(const AtomicFile&) = delete;
    AtomicFile& operator=(const AtomicFile&) = delete;
    ~AtomicFile() { abandon(); }

    std::ostream& stream() noexcept { return os_; }
    const std::filesystem::path& target() const noexcept { return target_; }
    const std::string& temp_path() const noexcept { return temp_; }

    void write(std::span<const std::byte> bytes) { os_.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size())); }
    void write(std::string_view text) { os_.write(text.data(), static_cast<std::streamsize>(text.size())); }

    // Makes the new contents visible under the target name. Throws io::Error("write") if any byte
    // could not be written or synced; the temporary is then removed and the target keeps its old contents.
    void commit()
    {
        if (fd_ < 0) throw Error("write", target_.string(), "commit() called twice or after a failure");
        os_.flush();
        const bool written = buf_.drain() && os_.good();
        int err = buf_.error();
        if (written && ::fsync(fd_) != 0) err = errno;
        if (!written || err != 0) {
            abandon();
            throw Error("write", target_.string(), "writing failed: " + (err ? detail::errno_text(err) : std::string("stream error")));
        }
        const int fd = fd_;
        fd_ = -1;
        if (::close(fd) != 0) {
            err = errno;
            ::unlink(temp_.c_str());
            throw Error("write", target_.string(), "closing failed: " + detail::errno_text(err));
        }
        if (::rename(temp_.c_str(), target_.c_str()) != 0) {
            err = errno;
            ::unlink(temp_.c_str());
            throw Error("write", target_.string(), "cannot rename the temporary file into place: " + detail::errno_text(err));
        }
        committed_ = true;
        sync_directory();
    }

    // Drops the temporary without touching the target (also what the destructor does).
    void abandon() noexcept
    {
        if (fd_ >= 0) {
            ::close(fd_);
            fd_ = -1;
        }
        if (!committed_ && !temp_.empty()) {
            ::unlink(temp_.c_str());
            temp_.clear();
        }
    }

private:
    // The rename itself is durable only once the directory entry is on disk. Best effort: some
    // file systems refuse to open or sync directories, and the data is already safe by then.
    void sync_directory() noexcept
    {
        std::filesystem::path dir = target_.parent_path();
        if (dir.empty()) dir = ".";
        const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
        if (dfd >= 0) {
            ::fsync(dfd);
            ::close(dfd);
        }
    }

    std::filesystem::path target_;
    std::string temp_;
    int fd_ = -1;
    bool committed_ = false;
    detail::FdStreamBuf buf_;
    std::ostream os_;
};

// Writes a whole buffer atomically.
inline void write_file_atomic(const std::filesystem::path& path, std::span<const std::byte> bytes)
{
    AtomicFile f(path);
    f.write(bytes);
    f.commit();
}
inline void write_file_atomic(const std::filesystem::path& path, std::string_view text)
{
    AtomicFile f(path);
    f.write(text);
    f.commit();
}

// Calls writer(std::ostream&) and commits if it returns; if it throws, nothing is left behind.
template <class Writer>
    requires requires(Writer w, std::ostream& os) { w(os); }
void write_file_atomic(const std::filesystem::path& path, Writer&& writer)
{
    AtomicFile f(path);
    writer(f.stream());
    f.commit();
}

}  // namespace parallax::io
