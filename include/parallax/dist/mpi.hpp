// parallax/dist/mpi.hpp: a thin layer over the MPI C API (Open MPI from Debian: libopenmpi-dev), the
// only parallax header that includes <mpi.h>; the program links MPI (CMake: parallax::mpi).
//
// `Environment` initialises and finalises MPI (as boost::mpi::environment); `Communicator` has rank and
// size, broadcast, all-reduce (sum and mean of float or double buffers, in place), all-gather, gather
// of small strings (JSON results) and abort; `data_parallel(comm)` hands the group to the trainers.
// Every MPI error becomes a parallax::dist::Error carrying MPI's own error string (the communicators
// return errors instead of aborting), and `run_ranks` ends the whole job with MPI_Abort when any rank
// throws, so a failed rank never leaves the others waiting.
//
// Reproducibility: `all_reduce_sum` adds the ranks' buffers in rank order (0 + 1 + 2 ...), each chunk of
// the buffer on one rank (a reduce-scatter and an all-gather), so every rank holds the same bits and the
// same ranks give the same numbers whatever algorithm the MPI library picks (MPI_Allreduce does not
// promise an order). It moves a ring all-reduce's bytes; `native = true` uses MPI_Allreduce instead.
//   parallax::dist::Environment env(argc, argv);
//   parallax::dist::Communicator world;
//   return parallax::dist::run_ranks(world, [&] { world.all_reduce_mean(grads.data(), grads.size()); ... });
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/data_parallel.hpp"

// The C API only: Open MPI and MPICH otherwise pull their deprecated C++ bindings into every C++ TU
// (and with them warnings in -Wextra builds).
#ifndef OMPI_SKIP_MPICXX
#define OMPI_SKIP_MPICXX 1
#endif
#ifndef MPICH_SKIP_MPICXX
#define MPICH_SKIP_MPICXX 1
#endif
#include <mpi.h>

#include <algorithm>
#include <climits>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace parallax::dist {

// "[parallax.mpi] <call>: <MPI's error string>", or "[parallax.mpi] <what>" for misuse.
struct Error : parallax::Error {
    explicit Error(const std::string& what) : parallax::Error("[parallax.mpi] " + what) {}
};

inline void check(int rc, std::string_view call)
{
    if (rc == MPI_SUCCESS) return;
    char text[MPI_MAX_ERROR_STRING];
    int len = 0;
    if (MPI_Error_string(rc, text, &len) != MPI_SUCCESS) len = std::snprintf(text, sizeof text, "MPI error %d", rc);
    throw Error(std::string(call) + ": " + std::string(text, std::size_t(std::max(len, 0))));
}

namespace detail {
template <class T>
MPI_Datatype datatype()
{
    if constexpr (std::is_same_v<T, float>) return MPI_FLOAT;
    else if constexpr (std::is_same_v<T, double>) return MPI_DOUBLE;
    else if constexpr (std::is_same_v<T, std::int32_t>) return MPI_INT32_T;
    else if constexpr (std::is_same_v<T, std::uint32_t>) return MPI_UINT32_T;
    else if constexpr (std::is_same_v<T, std::int64_t>) return MPI_INT64_T;
    else if constexpr (std::is_same_v<T, std::uint64_t>) return MPI_UINT64_T;
    else if constexpr (std::is_same_v<T, std::uint8_t> || std::is_same_v<T, char>) return MPI_BYTE;
    else static_assert(sizeof(T) == 0, "parallax::dist: no MPI datatype for this element type");
}

// MPI counts are int: a larger buffer goes in pieces of at most INT_MAX elements.
template <class F>
void in_chunks(std::size_t n, F&& f)
{
    constexpr std::size_t chunk = std::size_t(INT_MAX);
    for (std::size_t at = 0; at < n; at += chunk) f(at, int(std::min(chunk, n - at)));
}
}  // namespace detail

// MPI_Init_thread on construction, MPI_Finalize on destruction; FUNNELED by default (parallax's thread
// pools compute, only the thread that made the Environment calls MPI). A second Environment in the
// same process, or one after MPI was finalised, is refused.
class Environment {
public:
    Environment(int& argc, char**& argv, int required = MPI_THREAD_FUNNELED)
    {
        int done = 0, started = 0;
        MPI_Finalized(&done);
        MPI_Initialized(&started);
        if (done || started) throw Error("Environment: MPI was already initialised or finalised in this process");
        int provided = 0;
        check(MPI_Init_thread(&argc, &argv, required, &provided), "MPI_Init_thread");
        if (provided < required) {
            MPI_Finalize();
            throw Error("Environment: the MPI library provides thread level " + std::to_string(provided) + ", below the " +
                        std::to_string(required) + " asked for");
        }
    }
    Environment(const Environment&) = delete;
    Environment& operator=(const Environment&) = delete;
    ~Environment()
    {
        int done = 0;
        MPI_Finalized(&done);
        if (!done) MPI_Finalize();
    }
};

class Communicator {
public:
    // MPI_COMM_WORLD by default. Errors on it are returned to us (MPI_ERRORS_RETURN) and thrown as
    // dist::Error, instead of MPI's default of aborting the job with its own message.
    explicit Communicator(MPI_Comm comm = MPI_COMM_WORLD) : comm_(comm)
    {
        check(MPI_Comm_set_errhandler(comm_, MPI_ERRORS_RETURN), "MPI_Comm_set_errhandler");
        check(MPI_Comm_rank(comm_, &rank_), "MPI_Comm_rank");
        check(MPI_Comm_size(comm_, &size_), "MPI_Comm_size");
    }

    int rank() const noexcept { return rank_; }
    int size() const noexcept { return size_; }
    bool root() const noexcept { return rank_ == 0; }
    MPI_Comm native() const noexcept { return comm_; }

    void barrier() const { check(MPI_Barrier(comm_), "MPI_Barrier"); }

    // The same ranks on a communicator of their own (MPI_Comm_dup), whose messages never meet this
    // one's: for collectives that another thread runs at the same time (with MPI_THREAD_MULTIPLE). MPI
    // frees it at MPI_Finalize.
    Communicator duplicate() const
    {
        MPI_Comm dup = MPI_COMM_NULL;
        check(MPI_Comm_dup(comm_, &dup), "MPI_Comm_dup");
        return Communicator(dup);
    }

    template <class T>
    void broadcast(T* data, std::size_t n, int from = 0) const
    {
        detail::in_chunks(n, [&](std::size_t at, int count) {
            check(MPI_Bcast(data + at, count, detail::datatype<T>(), from, comm_), "MPI_Bcast");
        });
    }
    template <class T>
    void broadcast(std::vector<T>& v, int from = 0) const
    {
        std::uint64_t n = v.size();
        broadcast(&n, 1, from);
        v.resize(n);
        broadcast(v.data(), v.size(), from);
    }
    void broadcast(std::string& s, int from = 0) const
    {
        std::vector<char> v(s.begin(), s.end());
        broadcast(v, from);
        s.assign(v.begin(), v.end());
    }

    // In place: every rank ends with the sum over ranks, added in rank order (see the header comment).
    template <class T>
    void all_reduce_sum(T* data, std::size_t n, bool native = false) const
    {
        static_assert(std::is_floating_point_v<T>, "parallax::dist::all_reduce_sum: float or double buffers");
        if (size_ == 1 || n == 0) return;
        if (native) {
            detail::in_chunks(n, [&](std::size_t at, int count) {
                check(MPI_Allreduce(MPI_IN_PLACE, data + at, count, detail::datatype<T>(), MPI_SUM, comm_), "MPI_Allreduce");
            });
            return;
        }
        // Reduce-scatter then all-gather, both by hand so that the order is ours: the buffer is cut into
        // one chunk per rank, MPI_Alltoall brings every rank's copy of chunk r to rank r, which adds them
        // in rank order, and MPI_Allgather hands the summed chunks to everyone. Every element is added in
        // the same order on one rank, so all ranks get the same bits, and each rank sends and receives
        // 2 (size - 1) / size of the buffer (a ring all-reduce's volume), not size times it on rank 0.
        // Pieces of at most 1 Mi elements per rank bound the scratch and keep the counts in int; the
        // scratch is kept per thread (a fresh 8 MB buffer per call costs more in page faults than the
        // transfer), and a piece that divides evenly is sent from and gathered into the buffer itself.
        const std::size_t ranks = std::size_t(size_), piece = ranks << 20;
        thread_local std::vector<T> send, recv;
        for (std::size_t at = 0; at < n; at += piece) {
            const std::size_t m = std::min(piece, n - at), c = (m + ranks - 1) / ranks;
            const bool even = m == ranks * c;
            if (!even) {
                send.assign(ranks * c, T(0));
                std::copy_n(data + at, m, send.begin());
            }
            T* out = even ? data + at : send.data();  // rank r's summed chunk goes to out + r c, then is gathered in place
            recv.resize(ranks * c);
            check(MPI_Alltoall(out, int(c), detail::datatype<T>(), recv.data(), int(c), detail::datatype<T>(), comm_), "MPI_Alltoall");
            T* mine = out + std::size_t(rank_) * c;
            for (std::size_t i = 0; i < c; ++i) {
                T sum = recv[i];
                for (std::size_t r = 1; r < ranks; ++r) sum += recv[r * c + i];
                mine[i] = sum;
            }
            check(MPI_Allgather(MPI_IN_PLACE, 0, MPI_DATATYPE_NULL, out, int(c), detail::datatype<T>(), comm_), "MPI_Allgather");
            if (!even) std::copy_n(send.begin(), m, data + at);
        }
    }
    template <class T>
    void all_reduce_mean(T* data, std::size_t n, bool native = false) const
    {
        all_reduce_sum(data, n, native);
        const T inv = T(1) / T(size_);
        for (std::size_t i = 0; i < n; ++i) data[i] *= inv;
    }
    template <class T>
    T all_reduce_sum(T value) const
    {
        all_reduce_sum(&value, 1);
        return value;
    }

    // Every rank's n elements of `mine`, in rank order, into `all` (size x n) on every rank.
    template <class T>
    void all_gather(const T* mine, T* all, std::size_t n) const
    {
        if (n > std::size_t(INT_MAX)) throw Error("all_gather: " + std::to_string(n) + " elements per rank is over MPI's int count");
        check(MPI_Allgather(mine, int(n), detail::datatype<T>(), all, int(n), detail::datatype<T>(), comm_), "MPI_Allgather");
    }

    // Every rank's string (a JSON result, a log line) on rank `to`, in rank order; empty elsewhere.
    std::vector<std::string> gather(const std::string& s, int to = 0) const
    {
        if (s.size() > std::size_t(INT_MAX)) throw Error("gather: a string of " + std::to_string(s.size()) + " bytes is over MPI's int count");
        const int len = int(s.size());
        std::vector<int> lens(rank_ == to ? std::size_t(size_) : 0), offsets;
        check(MPI_Gather(&len, 1, MPI_INT, lens.data(), 1, MPI_INT, to, comm_), "MPI_Gather");
        std::vector<char> all;
        if (rank_ == to) {
            long long total = 0;
            for (int l : lens) offsets.push_back(int(total)), total += l;
            if (total > INT_MAX) throw Error("gather: " + std::to_string(total) + " bytes in all is over MPI's int count");
            all.resize(std::size_t(total));
        }
        check(MPI_Gatherv(s.data(), len, MPI_CHAR, all.data(), lens.data(), offsets.data(), MPI_CHAR, to, comm_), "MPI_Gatherv");
        std::vector<std::string> out;
        for (std::size_t r = 0; r < lens.size(); ++r) out.emplace_back(all.data() + offsets[r], std::size_t(lens[r]));
        return out;
    }

    // Ends every rank of the job (mpirun reports the code): what a failed rank must do, since the
    // others may be blocked in a collective it will never join.
    [[noreturn]] void abort(const std::string& message, int code = 1) const
    {
        std::fprintf(stderr, "rank %d of %d: %s\n", rank_, size_, message.c_str());
        std::fflush(stderr);
        MPI_Abort(comm_, code);
        std::abort();  // MPI_Abort does not return; this keeps [[noreturn]] honest if it did
    }

private:
    MPI_Comm comm_;
    int rank_ = 0, size_ = 1;
};

// The group of `comm` as the data-parallel trainers take it (core/data_parallel.hpp): the rank-ordered
// sum above (every rank the same bits) and a byte broadcast from rank 0. Holds a copy of the handle;
// the communicator must outlive the trainers that use it.
inline DataParallel data_parallel(const Communicator& comm)
{
    DataParallel dp;
    dp.rank = comm.rank();
    dp.size = comm.size();
    dp.sum = [comm](float* data, std::size_t n) { comm.all_reduce_sum(data, n); };
    dp.broadcast = [comm](void* data, std::size_t n) { comm.broadcast(static_cast<std::uint8_t*>(data), n); };
    dp.all_gather = [comm](const void* mine, void* all, std::size_t n) {
        comm.all_gather(static_cast<const std::uint8_t*>(mine), static_cast<std::uint8_t*>(all), n);
    };
    return dp;
}

// Runs f() on this rank and returns its exit code (0 when f returns void); an exception on any rank
// prints its message and aborts the whole job, so no rank hangs in a collective.
template <class F>
int run_ranks(const Communicator& comm, F&& f) noexcept
{
    try {
        if constexpr (std::is_void_v<decltype(f())>) {
            f();
            return 0;
        } else {
            return int(f());
        }
    } catch (const std::exception& e) {
        comm.abort(e.what());
    } catch (...) {
        comm.abort("an exception that is not a std::exception");
    }
}

}  // namespace parallax::dist
