// parallax/rl/cnn_feature_encoder.hpp: the end-to-end baseline's image encoder, trained by the RL loss (SPEC Decision 19, "none").
//
// The CNN nets' encoder (Conv1..Conv5, ConvBlocks of Base * {1, 2, 4, 8, 16} channels, 2x2 max-pools)
// on Shape<H, W, 3> images; features = e5 flattened, (batch, H/16 * W/16 * 16 Base), the same size as
// the CNN (Encoder-Decoder) extractor's bottleneck. Unlike the auxiliary extractors, forward keeps the
// activations and backward takes d loss / d features, so PPO's gradient trains it.
//   parallax::rl::CnnFeatureEncoder<Shape<64, 64, 3>, 16> enc; enc.init(rng);
//   enc.forward(images, feats, ctx); ...; enc.backward(images, dfeats, ctx);
#pragma once

#include "parallax/config.hpp"
#include "parallax/nets/detail/cnn_parts.hpp"

#include <algorithm>
#include <cstddef>

namespace parallax::rl {

template <ShapeType ImageShape, std::size_t Base>
class CnnFeatureEncoder {
public:
    using image_shape = ImageShape;
    using value_type = float;
    using Encoder = parallax::detail::CnnEncoder<ImageShape, Base, float>;
    using feature_shape = typename Encoder::e5_shape;  // (H/16, W/16, 16 Base)
    static constexpr std::size_t feature_size = feature_shape::size;
    static constexpr bool trained_by_rl = true;
    static constexpr std::size_t base = Base;

    Encoder encoder;

    void init(Rng& rng) { encoder.init(rng); }

    // features: (batch, feature_size). ctx.mode: eval while collecting, train in the PPO update.
    void forward(const Tensor<image_shape>& images, float* features, Context& ctx)
    {
        encoder.forward(images, e1_, e2_, e3_, e4_, e5_, cache_, ctx);
        std::copy_n(e5_.data(), e5_.size(), features);
        batch_ = images.batch();
    }
    // Accumulates the encoder's parameter gradients for d loss / d features of the last forward.
    void backward(const Tensor<image_shape>& images, const float* dfeatures, Context& ctx)
    {
        PARALLAX_ASSERT(images.batch() == batch_, "parallax::rl::CnnFeatureEncoder::backward: needs the forward of the same batch");
        de5_.resize(batch_);
        std::copy_n(dfeatures, de5_.size(), de5_.data());
        encoder.backward(images, e1_, e2_, e3_, e4_, e5_, de5_, nullptr, nullptr, nullptr, nullptr, cache_, ctx);
    }

    template <class F>
    void visit_parameters(F&& f) { encoder.visit_parameters(f); }
    template <class F>
    void visit_buffers(F&& f) { encoder.visit_buffers(f); }

private:
    typename Encoder::Cache cache_;
    Tensor<typename Encoder::e1_shape> e1_;
    Tensor<typename Encoder::e2_shape> e2_;
    Tensor<typename Encoder::e3_shape> e3_;
    Tensor<typename Encoder::e4_shape> e4_;
    Tensor<feature_shape> e5_, de5_;
    std::size_t batch_ = 0;
};

}  // namespace parallax::rl
