// parallax/core/workspace.hpp: scratch memory that lives for one forward or backward call.
//
// The tensors a layer needs only inside one call (the gradients that flow between the parts of a
// Swin block, between the layers of a Sequential, ...) come from a stack of memory per thread instead
// of each layer's Cache, so a net holds one set of them, not one per layer, as PyTorch's autograd
// frees an activation gradient once the next one is computed. A Frame marks the stack; what it took
// is given back when it closes, innermost first. The stack grows by chunks (what was taken never
// moves); when the outermost frame of a call that needed several closes, they become one chunk of the
// high-water size, so a loop of identical steps allocates nothing after its first.
// With PARALLAX_WORKSPACE_POISON (the test programs define it) every taken tensor starts as NaN, so
// a layer that reads scratch before writing it fails its tests.
//   parallax::Workspace::Frame frame;                        // this thread's workspace
//   auto d_hidden = frame.take<Shape<64, 384>>(x.batch());    // a Tensor view, valid until frame closes
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/shape.hpp"
#include "parallax/core/tensor.hpp"

#include <algorithm>
#include <cstddef>
#include <limits>
#include <new>
#include <vector>

namespace parallax {

class Workspace {
public:
    Workspace() = default;
    Workspace(const Workspace&) = delete;
    Workspace& operator=(const Workspace&) = delete;
    ~Workspace() { free_all(); }

    // The calling thread's workspace (what every layer uses).
    static Workspace& this_thread()
    {
        thread_local Workspace w;
        return w;
    }

    class Frame {
    public:
        explicit Frame(Workspace& w = Workspace::this_thread()) noexcept : w_(w), chunk_(w.chunk_), used_(w.used_), live_(w.live_)
        {
            ++w.depth_;
        }
        ~Frame() { w_.close(chunk_, used_, live_); }
        Frame(const Frame&) = delete;
        Frame& operator=(const Frame&) = delete;

        // `batch` samples of shape S, contents unspecified (NaN with PARALLAX_WORKSPACE_POISON).
        template <ShapeType S, class T = float>
        Tensor<S, T> take(std::size_t batch)
        {
            T* p = static_cast<T*>(w_.take(batch * S::size * sizeof(T)));
#ifdef PARALLAX_WORKSPACE_POISON
            if constexpr (std::numeric_limits<T>::has_quiet_NaN) std::fill_n(p, batch * S::size, std::numeric_limits<T>::quiet_NaN());
#endif
            return Tensor<S, T>::view(p, batch);
        }

    private:
        Workspace& w_;
        std::size_t chunk_, used_, live_;
    };

    std::size_t capacity_bytes() const noexcept
    {
        std::size_t n = 0;
        for (const auto& c : chunks_) n += c.bytes;
        return n;
    }
    std::size_t high_water_bytes() const noexcept { return peak_; }  // the most ever taken at once
    std::size_t allocations() const noexcept { return allocations_; }  // chunks allocated so far

    // Gives the memory back (outside every frame); the next call grows it again.
    void trim()
    {
        PARALLAX_ASSERT(depth_ == 0, "parallax::Workspace::trim: a frame is open");
        free_all();
        peak_ = 0;
    }

private:
    struct Chunk {
        std::byte* data;
        std::size_t bytes;
    };

    void* take(std::size_t bytes)
    {
        PARALLAX_ASSERT(depth_ > 0, "parallax::Workspace: take from an open Frame");
        bytes = (bytes + tensor_alignment - 1) / tensor_alignment * tensor_alignment;
        if (chunks_.empty() || used_ + bytes > chunks_[chunk_].bytes) {
            // Past the top nothing is live: the next chunk is used if it is large enough, else replaced.
            const std::size_t next = chunks_.empty() ? 0 : chunk_ + 1;
            while (chunks_.size() > next && chunks_[next].bytes < bytes) {
                release(chunks_[next]);
                chunks_.erase(chunks_.begin() + std::ptrdiff_t(next));
            }
            if (chunks_.size() == next) {
                const std::size_t size = std::max(bytes, capacity_bytes());  // at least doubles the stack
                chunks_.insert(chunks_.begin() + std::ptrdiff_t(next),
                               Chunk{static_cast<std::byte*>(::operator new(size, std::align_val_t{tensor_alignment})), size});
                ++allocations_;
            }
            chunk_ = next, used_ = 0;
        }
        void* p = chunks_[chunk_].data + used_;
        used_ += bytes;
        live_ += bytes;
        peak_ = std::max(peak_, live_);
        return p;
    }

    void close(std::size_t chunk, std::size_t used, std::size_t live) noexcept
    {
        chunk_ = chunk, used_ = used, live_ = live;
        if (--depth_ > 0 || chunks_.size() <= 1) return;
        // Nothing is live: one chunk of the high-water size replaces the several this call needed. Out
        // of memory, the chunks stay as they are (the next call works in them as this one did).
        void* one = ::operator new(peak_, std::align_val_t{tensor_alignment}, std::nothrow);
        if (!one) return;
        free_all();
        chunks_.push_back({static_cast<std::byte*>(one), peak_});
        ++allocations_;
    }

    static void release(Chunk& c) noexcept { ::operator delete(c.data, std::align_val_t{tensor_alignment}); }
    void free_all() noexcept
    {
        for (auto& c : chunks_) release(c);
        chunks_.clear();
        chunk_ = used_ = live_ = 0;
    }

    std::vector<Chunk> chunks_;
    std::size_t chunk_ = 0, used_ = 0;  // the top: chunk index and bytes used in it
    std::size_t live_ = 0, peak_ = 0;   // bytes taken by open frames, and the most ever
    std::size_t allocations_ = 0;
    int depth_ = 0;
};

}  // namespace parallax
