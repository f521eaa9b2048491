// parallax/optim/param_list.hpp: every Param of one or more nets as a flat, type-erased list.
//
// Walks `visit_parameters` once and keeps (name, value, grad, size, shape) per Param, so optimizers and
// clipping work on plain pointers whatever the Param's static shape. Each Param also gets an offset
// in a padded flat index space (multiples of `ParamList::align` elements): optimizer state lives at
// those offsets, and work is cut into blocks of it, so the SIMD phase never depends on the threads.
//   parallax::optim::ParamList<float> params(policy, "pi");   // "pi.0.weight", ...
//   params.add(value_net, "vf");
#pragma once

#include "parallax/autodiff/param.hpp"
#include "parallax/config.hpp"
#include "parallax/core/thread_pool.hpp"

#include <algorithm>
#include <cstddef>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace parallax::optim {

template <class T>
struct ParamRef {
    std::string name;                    // PyTorch state_dict name ("0.weight")
    T* value = nullptr;                  // (size)
    T* grad = nullptr;                   // (size)
    std::size_t size = 0;
    std::span<const std::size_t> shape;  // the Param's static dims, in memory order
    std::size_t offset = 0;              // start in the padded flat index space

    std::size_t rank() const noexcept { return shape.size(); }
};

template <class T>
class ParamList {
public:
    using value_type = T;
    // Offsets are multiples of this many elements (64 bytes of doubles, 256 of floats).
    static constexpr std::size_t align = 64;

    ParamList() = default;
    template <ParameterHolder Net>
    explicit ParamList(Net& net, std::string_view prefix = {})
    {
        add(net, prefix);
    }

    // Appends every Param of `net`, names prefixed with "prefix." when a prefix is given.
    template <ParameterHolder Net>
    void add(Net& net, std::string_view prefix = {})
    {
        net.visit_parameters([&](std::string_view name, auto& p) {
            using P = std::remove_cvref_t<decltype(p)>;
            static_assert(is_param<P>::value, "parallax::optim::ParamList: visit_parameters must pass Param<S, T>");
            static_assert(std::is_same_v<typename P::value_type, T>,
                          "parallax::optim::ParamList: every Param must hold the list's scalar type T");
            push(name, prefix, p.value.data(), p.grad.data(), P::size,
                 std::span<const std::size_t>(P::shape::dims.data(), P::shape::rank));
        });
    }

    // A raw tensor (for callers with parameters outside a layer, such as PPO's log-std).
    void add_raw(std::string_view name, T* value, T* grad, std::size_t size, std::span<const std::size_t> shape)
    {
        push(name, {}, value, grad, size, shape);
    }

    std::size_t size() const noexcept { return params_.size(); }
    bool empty() const noexcept { return params_.empty(); }
    // Learnable scalars, as PyTorch's sum(p.numel()).
    std::size_t numel() const noexcept { return numel_; }
    // End of the padded flat index space: state buffers hold this many elements.
    std::size_t padded_size() const noexcept { return padded_; }

    const ParamRef<T>& operator[](std::size_t i) const noexcept { return params_[i]; }
    std::span<const ParamRef<T>> params() const noexcept { return params_; }
    auto begin() const noexcept { return params_.begin(); }
    auto end() const noexcept { return params_.end(); }

    // Index of the parameter called `name`, or size() when there is none.
    std::size_t find(std::string_view name) const noexcept
    {
        for (std::size_t i = 0; i < params_.size(); ++i)
            if (params_[i].name == name) return i;
        return params_.size();
    }

    void zero_grad() const noexcept
    {
        for (const auto& p : params_) std::fill_n(p.grad, p.size, T(0));
    }

    // f(i, first, last): the real elements [first, last) of parameter i that fall into the padded flat
    // range [begin, end), parameters in order. Padding is skipped.
    template <class F>
    void for_range(std::size_t begin, std::size_t end, F&& f) const
    {
        auto it = std::upper_bound(params_.begin(), params_.end(), begin,
                                   [](std::size_t v, const ParamRef<T>& p) { return v < p.offset; });
        std::size_t i = it == params_.begin() ? 0 : std::size_t(it - params_.begin()) - 1;
        for (; i < params_.size() && params_[i].offset < end; ++i) {
            const auto& p = params_[i];
            const std::size_t lo = std::max(begin, p.offset) - p.offset;
            const std::size_t hi = std::min(end, p.offset + p.size);
            if (hi > p.offset + lo) f(i, lo, hi - p.offset);
        }
    }

    // Calls f(first, last) on elementwise work over the padded flat space, cut into blocks of
    // `block` elements (a multiple of align) and spread across `pool` when there is more than one block.
    template <class F>
    void parallel_blocks(ThreadPool* pool, std::size_t block, F&& f) const
    {
        const std::size_t blocks = (padded_ + block - 1) / block;
        parallel_for(pool, blocks, [&](std::size_t b0, std::size_t b1) {
            f(b0 * block, std::min(b1 * block, padded_));
        });
    }

private:
    PARALLAX_NOINLINE void push(std::string_view name, std::string_view prefix, T* value, T* grad, std::size_t size,
                                std::span<const std::size_t> shape)  // out of line: add()'s visitor is one call per Param type
    {
        PARALLAX_ASSERT(value != nullptr && grad != nullptr, "parallax::optim::ParamList: a parameter has no storage");
        for (const auto& q : params_)
            PARALLAX_ASSERT(q.value != value, "parallax::optim::ParamList: the same Param was visited twice");
        ParamRef<T> r;
        r.name = join_name(prefix, name);
        r.value = value;
        r.grad = grad;
        r.size = size;
        r.shape = shape;
        r.offset = padded_;
        params_.push_back(std::move(r));
        numel_ += size;
        padded_ += (size + align - 1) / align * align;
    }

    std::vector<ParamRef<T>> params_;
    std::size_t numel_ = 0;
    std::size_t padded_ = 0;
};

template <ParameterHolder Net>
ParamList(Net&, std::string_view = {}) -> ParamList<typename Net::value_type>;

}  // namespace parallax::optim
