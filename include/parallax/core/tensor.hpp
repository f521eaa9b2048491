// parallax/core/tensor.hpp: a batch of samples of compile-time shape S, 64-byte aligned.
//
// Memory is [batch][S...] row-major. A Tensor either owns its storage or views someone else's
// (`Tensor::view`, `reshape`, `samples`); views are as cheap as a pointer. Copying deep-copies
// into owned storage, and assigning copies values, as Eigen::Matrix and Eigen::Map do.
//   parallax::Tensor<parallax::Shape<64, 64, 3>> images(8);         // 8 zeroed RGB images
//   auto tokens = images.reshape<parallax::Shape<4096, 3>>();         // a view, no copy
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/shape.hpp"

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <new>
#include <utility>

namespace parallax {

inline constexpr std::size_t tensor_alignment = 64;  // one cache line, one AVX-512 register

namespace detail {
template <class T>
T* aligned_alloc_zeroed(std::size_t n)
{
    if (n == 0) return nullptr;
    void* p = ::operator new(n * sizeof(T), std::align_val_t{tensor_alignment});
    std::memset(p, 0, n * sizeof(T));
    return static_cast<T*>(p);
}
template <class T>
void aligned_free(T* p) noexcept
{
    if (p) ::operator delete(static_cast<void*>(p), std::align_val_t{tensor_alignment});
}
}  // namespace detail

template <ShapeType S, class T = float>
class Tensor {
public:
    using shape = S;
    using value_type = T;
    static constexpr std::size_t sample_size = S::size;

    Tensor() = default;
    explicit Tensor(std::size_t batch) { resize(batch); }
    ~Tensor() { release(); }

    Tensor(const Tensor& o) : Tensor(o.batch_) { std::copy_n(o.data_, o.size(), data_); }
    Tensor(Tensor&& o) noexcept
        : data_(std::exchange(o.data_, nullptr)), batch_(std::exchange(o.batch_, 0)),
          capacity_(std::exchange(o.capacity_, 0)), owns_(std::exchange(o.owns_, false)) {}

    // Assignment copies values. A view keeps pointing where it pointed, so its batch must match.
    Tensor& operator=(const Tensor& o)
    {
        if (this == &o) return *this;
        resize(o.batch_);
        std::copy_n(o.data_, o.size(), data_);
        return *this;
    }
    Tensor& operator=(Tensor&& o) noexcept
    {
        if (this == &o) return *this;
        release();
        data_ = std::exchange(o.data_, nullptr);
        batch_ = std::exchange(o.batch_, 0);
        capacity_ = std::exchange(o.capacity_, 0);
        owns_ = std::exchange(o.owns_, false);
        return *this;
    }

    // A non-owning tensor over `batch` samples at `data` (which must outlive it).
    static Tensor view(T* data, std::size_t batch)
    {
        Tensor t;
        t.data_ = data;
        t.batch_ = batch;
        t.capacity_ = batch * sample_size;
        t.owns_ = false;
        return t;
    }

    // Owned tensors grow only when needed, so a loop that resizes to the same batch never allocates.
    // New elements are zero; kept elements keep their values.
    void resize(std::size_t batch)
    {
        if (batch == batch_) return;
        const std::size_t n = batch * sample_size;
        if (!owns_ && data_ != nullptr) {
            PARALLAX_ASSERT(n <= capacity_, "parallax::Tensor: a view cannot grow past the memory it views");
            batch_ = batch;
            return;
        }
        if (n > capacity_) {
            T* fresh = detail::aligned_alloc_zeroed<T>(n);
            if (data_) std::copy_n(data_, size(), fresh);
            release();
            data_ = fresh;
            capacity_ = n;
            owns_ = true;
        }
        batch_ = batch;
    }

    std::size_t batch() const noexcept { return batch_; }
    std::size_t size() const noexcept { return batch_ * sample_size; }
    bool empty() const noexcept { return size() == 0; }
    bool owns() const noexcept { return owns_; }

    T* data() noexcept { return data_; }
    const T* data() const noexcept { return data_; }
    T* begin() noexcept { return data_; }
    T* end() noexcept { return data_ + size(); }
    const T* begin() const noexcept { return data_; }
    const T* end() const noexcept { return data_ + size(); }
    T* sample(std::size_t b) noexcept { return data_ + b * sample_size; }
    const T* sample(std::size_t b) const noexcept { return data_ + b * sample_size; }

    T& operator[](std::size_t i) noexcept { return data_[i]; }
    const T& operator[](std::size_t i) const noexcept { return data_[i]; }

    // t(b, i, j, ...): sample b, then one index per dimension of S.
    template <class... I>
        requires(sizeof...(I) == S::rank)
    T& operator()(std::size_t b, I... idx) noexcept { return data_[b * sample_size + offset(idx...)]; }
    template <class... I>
        requires(sizeof...(I) == S::rank)
    const T& operator()(std::size_t b, I... idx) const noexcept { return data_[b * sample_size + offset(idx...)]; }

    template <class... I>
    static constexpr std::size_t offset(I... idx) noexcept
    {
        std::size_t o = 0, k = 0;
        ((o += static_cast<std::size_t>(idx) * S::stride(k++)), ...);
        return o;
    }

    void fill(T v) noexcept { std::fill_n(data_, size(), v); }
    void zero() noexcept { fill(T(0)); }

    // Views. The data stays where it is; the view must not outlive this tensor's storage.
    template <ShapeType S2>
    Tensor<S2, T> reshape() noexcept
    {
        static_assert(S2::size == S::size, "parallax::Tensor::reshape: the new shape must hold as many elements per sample");
        return Tensor<S2, T>::view(data_, batch_);
    }
    template <ShapeType S2>
    const Tensor<S2, T> reshape() const noexcept
    {
        static_assert(S2::size == S::size, "parallax::Tensor::reshape: the new shape must hold as many elements per sample");
        return Tensor<S2, T>::view(const_cast<T*>(data_), batch_);
    }
    Tensor samples(std::size_t first, std::size_t count)
    {
        PARALLAX_ASSERT(first + count <= batch_, "parallax::Tensor::samples: range past the batch");
        return view(data_ + first * sample_size, count);
    }
    const Tensor samples(std::size_t first, std::size_t count) const
    {
        PARALLAX_ASSERT(first + count <= batch_, "parallax::Tensor::samples: range past the batch");
        return view(const_cast<T*>(data_) + first * sample_size, count);
    }
    Tensor view() noexcept { return view(data_, batch_); }

private:
    void release() noexcept
    {
        if (owns_) detail::aligned_free(data_);
        data_ = nullptr;
        batch_ = capacity_ = 0;
        owns_ = false;
    }

    T* data_ = nullptr;
    std::size_t batch_ = 0;
    std::size_t capacity_ = 0;  // elements
    bool owns_ = false;
};

template <class T>
struct is_tensor : std::false_type {};
template <class S, class T>
struct is_tensor<Tensor<S, T>> : std::true_type {};

}  // namespace parallax
