// parallax/vision/stereo_loader.hpp: one split of a stereo dataset folder as batches of [0,1] tensors.
//
// Wraps vision::StereoFolder (docs/CONVENTIONS.md "Stereo dataset folder") for a compile-time size:
// pair k of the split goes into sample b of two Tensor<Shape<H, W, 3>> (left, right), decoded on the
// pool when loading a batch. A folder of another size, an empty split, and a bad or missing PNG are
// io::Errors naming the file. `cache` keeps the decoded uint8 pairs in memory (small sets only).
//   parallax::vision::StereoLoader<224, 224> train(folder, "train");
//   train.load_batch(indices, left, right, &pool);   // left, right resized to indices.size()
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/tensor.hpp"
#include "parallax/core/thread_pool.hpp"
#include "parallax/io/error.hpp"
#include "parallax/vision/stereo_folder.hpp"

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace parallax::vision {

template <std::size_t H, std::size_t W, class T = float>
class StereoLoader {
public:
    using image_shape = Shape<H, W, 3>;
    static constexpr std::size_t height = H, width = W;

    StereoLoader(const StereoFolder& folder, std::string split, bool cache = false, ThreadPool* pool = nullptr)
        : folder_(&folder), split_(std::move(split)), indices_(folder.indices(split_))
    {
        const std::string manifest = (folder.root() / "manifest.json").string();
        if (folder.width() != W || folder.height() != H)
            throw io::Error("shape", manifest, "images are " + std::to_string(folder.width()) + "x" + std::to_string(folder.height()) +
                                                   " (WxH), this net was built for " + std::to_string(W) + "x" + std::to_string(H));
        if (indices_.empty()) throw io::Error("missing", manifest, "the split '" + split_ + "' has no pairs");
        if (cache) {
            cache_.resize(indices_.size() * 2 * H * W * 3);
            parallel_for(pool, indices_.size(), [&](std::size_t k0, std::size_t k1) {
                for (std::size_t k = k0; k < k1; ++k) decode(k, cache_.data() + k * 2 * H * W * 3);
            });
        }
    }

    std::size_t size() const noexcept { return indices_.size(); }
    const std::string& split() const noexcept { return split_; }
    const StereoFolder& folder() const noexcept { return *folder_; }
    // "test/000042": how logs and sample files name pair k.
    std::string name(std::size_t k) const { return split_ + "/" + folder_->info(indices_.at(k)).id; }

    // Pair k of the split into sample b.
    void load(std::size_t k, Tensor<image_shape, T>& left, Tensor<image_shape, T>& right, std::size_t b) const
    {
        PARALLAX_ASSERT(k < indices_.size(), "parallax::vision::StereoLoader: pair index past the split");
        PARALLAX_ASSERT(b < left.batch() && b < right.batch(), "parallax::vision::StereoLoader: sample index past the batch");
        std::vector<std::uint8_t> local;
        const std::uint8_t* px;
        if (!cache_.empty()) {
            px = cache_.data() + k * 2 * H * W * 3;
        } else {
            local.resize(2 * H * W * 3);
            decode(k, local.data());
            px = local.data();
        }
        T* l = left.sample(b);
        T* r = right.sample(b);
        for (std::size_t i = 0; i < H * W * 3; ++i) l[i] = T(px[i]) / T(255), r[i] = T(px[H * W * 3 + i]) / T(255);
    }

    // Pairs ks[0], ks[1], ... into samples 0, 1, ...; the tensors are resized to ks.size().
    void load_batch(std::span<const std::size_t> ks, Tensor<image_shape, T>& left, Tensor<image_shape, T>& right,
                    ThreadPool* pool = nullptr) const
    {
        left.resize(ks.size());
        right.resize(ks.size());
        parallel_for(pool, ks.size(), [&](std::size_t b0, std::size_t b1) {
            for (std::size_t b = b0; b < b1; ++b) load(ks[b], left, right, b);
        });
    }

private:
    void decode(std::size_t k, std::uint8_t* out) const  // (2, H, W, 3): left then right
    {
        const StereoFolderSample s = folder_->load(indices_[k], /*with_depth=*/false);
        std::copy(s.left.pixels().begin(), s.left.pixels().end(), out);
        std::copy(s.right.pixels().begin(), s.right.pixels().end(), out + H * W * 3);
    }

    const StereoFolder* folder_;
    std::string split_;
    std::vector<std::size_t> indices_;  // positions in the folder's manifest
    std::vector<std::uint8_t> cache_;   // (pairs, 2, H, W, 3) when caching
};

}  // namespace parallax::vision
