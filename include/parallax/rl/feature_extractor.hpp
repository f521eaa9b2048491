// parallax/rl/feature_extractor.hpp: image features for the navigation policy from a net trained on an auxiliary task (SPEC Decision 19).
//
// Wraps one of the four view-synthesis nets (CnnEncoderDecoder, CnnUNet, SwinEncoderDecoder, SwinUNet)
// with the task it learns: autoencoder (reconstruct the left image), view synthesis (left -> right
// and back, one direction per batch), depth output or depth bottleneck (predict the simulator's depth,
// replicated over the 3 output channels so the net is the same size). Features, (batch, feature_size):
// the encoder's latent (bottleneck, then U-Net skips deep to shallow), or for depth output the
// predicted depth map (H * W). They are detached: the policy's loss never reaches the net.
//   parallax::rl::AuxFeatureExtractor<parallax::CnnEncoderDecoderCpu<Shape<64, 64, 3>>, AuxTask::view_synthesis> fx;
//   fx.features(images, out, ctx);  double loss = fx.loss_and_backward(left, right, depth, 0.f, ctx);
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/context.hpp"
#include "parallax/core/tensor.hpp"
#include "parallax/optim/losses.hpp"

#include <algorithm>
#include <cstddef>
#include <string>
#include <string_view>

namespace parallax::rl {

// none = the end-to-end baseline (rl/cnn_feature_encoder.hpp), trained by the RL loss.
enum class AuxTask { none, autoencoder, view_synthesis, depth_output, depth_bottleneck };

inline std::string_view to_string(AuxTask t) noexcept
{
    switch (t) {
    case AuxTask::none: return "none";
    case AuxTask::autoencoder: return "autoencoder";
    case AuxTask::view_synthesis: return "view_synthesis";
    case AuxTask::depth_output: return "depth_output";
    case AuxTask::depth_bottleneck: return "depth_bottleneck";
    }
    return "?";
}
inline AuxTask aux_task_from_name(std::string_view name)
{
    for (AuxTask t : {AuxTask::none, AuxTask::autoencoder, AuxTask::view_synthesis, AuxTask::depth_output, AuxTask::depth_bottleneck})
        if (name == to_string(t)) return t;
    PARALLAX_ASSERT(false, "parallax::rl::aux_task_from_name: the extractor must be none, autoencoder, view_synthesis, depth_output or depth_bottleneck");
    return AuxTask::none;
}

template <class Net, AuxTask Task>
class AuxFeatureExtractor {
    static_assert(Task != AuxTask::none, "parallax::rl::AuxFeatureExtractor: AuxTask::none is the end-to-end CnnFeatureEncoder");

public:
    using net_type = Net;
    using image_shape = typename Net::in_shape;
    using value_type = float;
    static constexpr AuxTask task = Task;
    static constexpr bool trained_by_rl = false;
    static constexpr std::size_t height = image_shape::dim(0), width = image_shape::dim(1);
    static constexpr std::size_t feature_size = Task == AuxTask::depth_output ? height * width : Net::Latent::feature_size;

    Net net;
    optim::LossConfig loss;  // Decision 3: Smooth L1, beta 1
    float depth_max = 30.f;  // m: depth targets are min(depth / depth_max, 1), sky = 1

    void init(Rng& rng) { net.init(rng); }

    // Inference-mode features of a batch: out is (batch, feature_size), row-major.
    void features(const Tensor<image_shape>& images, float* out, Context& ctx)
    {
        Context eval{Mode::eval, ctx.pool};
        if constexpr (Task == AuxTask::depth_output) {
            net.forward(images, 0.f, pred_, cache_, eval);
            for (std::size_t b = 0; b < images.batch(); ++b) {
                const float* p = pred_.sample(b);
                for (std::size_t i = 0; i < height * width; ++i) out[b * feature_size + i] = p[i * 3];
            }
        } else {
            net.encode(images, latent_, cache_, eval);
            for (std::size_t b = 0; b < images.batch(); ++b) flatten_latent(latent_, b, out + b * feature_size);
        }
    }

    // The auxiliary loss of one batch and its gradients (accumulated into the net's Params; the caller
    // steps the optimizer). depth: metres (H, W) per sample, used by the depth tasks; direction (view
    // synthesis): 0 = left -> right, 1 = right -> left.
    double loss_and_backward(const Tensor<image_shape>& left, const Tensor<image_shape>& right, const float* depth, float direction,
                             Context& ctx)
    {
        const Tensor<image_shape>* input = &left;
        const Tensor<image_shape>* target = &left;
        float dir = 0.f;
        if constexpr (Task == AuxTask::view_synthesis) {
            dir = direction;
            input = direction == 0.f ? &left : &right;
            target = direction == 0.f ? &right : &left;
        } else if constexpr (Task == AuxTask::depth_output || Task == AuxTask::depth_bottleneck) {
            depth_target(depth, left.batch(), target_);
            target = &target_;
        }
        net.forward(*input, dir, pred_, cache_, ctx);
        const double l = loss(pred_, *target, &dpred_);
        net.backward(*input, dir, pred_, dpred_, cache_, ctx);
        return l;
    }

    // min(depth / depth_max, 1) replicated over 3 channels; +inf (sky) and beyond become 1.
    void depth_target(const float* depth, std::size_t batch, Tensor<image_shape>& t) const
    {
        t.resize(batch);
        for (std::size_t i = 0; i < batch * height * width; ++i) {
            const float d = std::min(depth[i] / depth_max, 1.f);
            float* px = t.data() + i * 3;
            px[0] = px[1] = px[2] = d;
        }
    }

    const Tensor<image_shape>& last_prediction() const noexcept { return pred_; }

    template <class F>
    void visit_parameters(F&& f) { net.visit_parameters(f); }
    template <class F>
    void visit_buffers(F&& f)
    {
        if constexpr (requires { net.visit_buffers(f); }) net.visit_buffers(f);
    }

private:
    // Bottleneck first, then the U-Net skips from deep to shallow (SPEC §1.6).
    static void flatten_latent(const typename Net::Latent& z, std::size_t b, float* out)
    {
        auto put = [&](const auto& t) {
            using S = typename std::remove_cvref_t<decltype(t)>::shape;
            out = std::copy_n(t.sample(b), S::size, out);
        };
        z.visit([&](std::string_view, const auto& t) { put(t); });
    }

    typename Net::Cache cache_;
    typename Net::Latent latent_;
    Tensor<image_shape> pred_, dpred_, target_;
};

}  // namespace parallax::rl
