// parallax/vision/image.hpp: run-time sized images for evaluation code (KITTI is 375x1242, SGM works
// on whatever it is given), and views of them or of compile-time Tensors.
//
// Layout is (H, W, C) row-major, channels last, as everywhere in parallax; `stride` counts elements
// between rows so a view can cut a crop without copying. Pixels are T (uint8 for 8-bit data, float
// for [0,1] images and depth in metres).
//   parallax::vision::Image<float> depth(1242, 375, 1);
//   auto crop = depth.view().crop(44, 124, 1152, 218);   // x, y, width, height
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/tensor.hpp"

#include <cstddef>
#include <cstdint>
#include <type_traits>
#include <vector>

namespace parallax::vision {

template <class T>
struct ImageView {
    T* data = nullptr;
    std::size_t width = 0, height = 0, channels = 1;
    std::size_t stride = 0;  // elements from one row to the next (>= width * channels)

    ImageView() = default;
    ImageView(T* d, std::size_t w, std::size_t h, std::size_t c = 1, std::size_t row_stride = 0)
        : data(d), width(w), height(h), channels(c), stride(row_stride ? row_stride : w * c)
    {
        PARALLAX_ASSERT(stride >= width * channels, "parallax::vision::ImageView: row stride shorter than a row");
    }
    // A const view of a mutable one.
    operator ImageView<const T>() const { return {data, width, height, channels, stride}; }

    T* row(std::size_t y) const noexcept { return data + y * stride; }
    T& operator()(std::size_t y, std::size_t x, std::size_t c = 0) const noexcept { return data[y * stride + x * channels + c]; }
    std::size_t pixels() const noexcept { return width * height; }
    bool empty() const noexcept { return width == 0 || height == 0; }
    bool contiguous() const noexcept { return stride == width * channels; }

    ImageView crop(std::size_t x, std::size_t y, std::size_t w, std::size_t h) const
    {
        PARALLAX_ASSERT(x + w <= width && y + h <= height, "parallax::vision::ImageView::crop: window past the image");
        return {data + y * stride + x * channels, w, h, channels, stride};
    }
};

template <class T>
class Image {
public:
    using value_type = T;
    Image() = default;
    Image(std::size_t w, std::size_t h, std::size_t c = 1, T fill = T{}) : width_(w), height_(h), channels_(c), pixels_(w * h * c, fill) {}
    // Deep copy of any view.
    template <class U>
        requires std::is_same_v<std::remove_const_t<U>, T>
    explicit Image(ImageView<U> v) : Image(v.width, v.height, v.channels)
    {
        for (std::size_t y = 0; y < v.height; ++y)
            for (std::size_t i = 0; i < v.width * v.channels; ++i) pixels_[(y * v.width) * v.channels + i] = v.row(y)[i];
    }

    std::size_t width() const noexcept { return width_; }
    std::size_t height() const noexcept { return height_; }
    std::size_t channels() const noexcept { return channels_; }
    std::size_t size() const noexcept { return pixels_.size(); }
    bool empty() const noexcept { return pixels_.empty(); }
    T* data() noexcept { return pixels_.data(); }
    const T* data() const noexcept { return pixels_.data(); }
    std::vector<T>& pixels() noexcept { return pixels_; }
    const std::vector<T>& pixels() const noexcept { return pixels_; }

    T& operator()(std::size_t y, std::size_t x, std::size_t c = 0) noexcept { return pixels_[(y * width_ + x) * channels_ + c]; }
    const T& operator()(std::size_t y, std::size_t x, std::size_t c = 0) const noexcept { return pixels_[(y * width_ + x) * channels_ + c]; }

    ImageView<T> view() noexcept { return {pixels_.data(), width_, height_, channels_}; }
    ImageView<const T> view() const noexcept { return {pixels_.data(), width_, height_, channels_}; }
    operator ImageView<const T>() const noexcept { return view(); }

private:
    std::size_t width_ = 0, height_ = 0, channels_ = 0;
    std::vector<T> pixels_;
};

// Sample `b` of a batch of (H, W, C) images as a view (no copy).
template <std::size_t H, std::size_t W, std::size_t C, class T>
ImageView<T> view_of(Tensor<Shape<H, W, C>, T>& t, std::size_t b = 0)
{
    PARALLAX_ASSERT(b < t.batch(), "parallax::vision::view_of: sample index past the batch");
    return {t.sample(b), W, H, C};
}
template <std::size_t H, std::size_t W, std::size_t C, class T>
ImageView<const T> view_of(const Tensor<Shape<H, W, C>, T>& t, std::size_t b = 0)
{
    PARALLAX_ASSERT(b < t.batch(), "parallax::vision::view_of: sample index past the batch");
    return {t.sample(b), W, H, C};
}

}  // namespace parallax::vision
