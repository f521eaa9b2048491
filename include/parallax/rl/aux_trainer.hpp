// parallax/rl/aux_trainer.hpp: trains a feature extractor on its auxiliary task beside PPO (SPEC Decision 19, §4.5).
//
// Every environment step adds the stereo frames the policy saw (left, right RGB8, left depth in metres);
// every `every` new frames the extractor takes one AdamW step on a batch of the newest `batch` of them
// (colour jitter with p = 0.5, one jitter per pair), learning rate from 1e-3 to 1e-6 by a constant factor
// over the run (ExponentialLr). View synthesis draws one direction per batch (Decision 7). The frame ring,
// counters and RNG are plain state, so a checkpoint restores the trainer exactly.
// Data parallel (`distribute`, core/data_parallel.hpp): every rank adds the same frames (all ranks'
// environments, in order) and trains on its share of each batch (jitter drawn per global pair); the
// gradients and the loss meet in one all-reduce and every rank takes the same AdamW step. BatchNorm's
// batch statistics are each share's own (as PyTorch DDP without SyncBatchNorm), its running statistics
// rank 0's, broadcast after each update.
//   parallax::rl::AuxTrainer trainer(extractor, cfg, total_updates, seed, &pool);
//   trainer.add(left.rgb.data(), right.rgb.data(), left.depth.data()); trainer.step();
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/context.hpp"
#include "parallax/core/data_parallel.hpp"
#include "parallax/core/random.hpp"
#include "parallax/core/tensor.hpp"
#include "parallax/core/thread_pool.hpp"
#include "parallax/optim/adamw.hpp"
#include "parallax/optim/grad_sync.hpp"
#include "parallax/optim/losses.hpp"
#include "parallax/optim/schedule.hpp"
#include "parallax/vision/augment.hpp"

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>
#include <utility>
#include <vector>

namespace parallax::rl {

struct AuxTrainerConfig {
    std::size_t every = 8;       // new frames per update
    std::size_t batch = 8;       // the newest frames in each update (<= every keeps each frame used once)
    double jitter = 0.5;         // colour jitter probability per pair
    double lr_from = 1e-3;
    double lr_to = 1e-6;
    double weight_decay = 0.01;  // AdamW (torch's default; the thesis names AdamW only)
    bool bidirectional = true;   // view synthesis: one random direction per batch; false: left -> right only
    float depth_max = 30.f;      // m, depth targets are min(depth / depth_max, 1)
    optim::LossConfig loss;      // Decision 3

    template <class V>
    void fields(V& v)
    {
        v("every", every);
        v("batch", batch);
        v("jitter", jitter);
        v("lr_from", lr_from);
        v("lr_to", lr_to);
        v("weight_decay", weight_decay);
        v("bidirectional", bidirectional);
        v("depth_max", depth_max);
        v("loss", loss);
    }
};

template <class Extractor>
class AuxTrainer {
public:
    using image_shape = typename Extractor::image_shape;
    static constexpr std::size_t pixels = image_shape::dim(0) * image_shape::dim(1);

    AuxTrainer(Extractor& fx, const AuxTrainerConfig& cfg, std::uint64_t total_updates, std::uint64_t seed, ThreadPool* pool = nullptr)
        : fx_(fx), cfg_(cfg), schedule_{cfg.lr_from, cfg.lr_to, total_updates > 0 ? total_updates : 1},
          opt_(fx, {.lr = cfg.lr_from, .weight_decay = cfg.weight_decay}, {}, pool), pool_(pool), rng_(seed)
    {
        PARALLAX_ASSERT(cfg.every > 0 && cfg.batch > 0, "parallax::rl::AuxTrainer: every and batch must be > 0");
        fx_.loss = cfg.loss;
        fx_.depth_max = cfg.depth_max;
        left_.resize(cfg.batch);
        right_.resize(cfg.batch);
        depth_.assign(cfg.batch * pixels, 0.f);
        in_left_.resize(cfg.batch);
        in_right_.resize(cfg.batch);
    }

    // Trains as one rank of `dp` from here on, from rank 0's weights (broadcast now). Each rank needs at
    // least one frame of a batch.
    void distribute(DataParallel dp)
    {
        PARALLAX_ASSERT(std::size_t(dp.size) <= cfg_.batch, "parallax::rl::AuxTrainer::distribute: more ranks than frames in a batch");
        sync_.join(std::move(dp));
        fx_.visit_parameters([&](std::string_view, auto& p) { sync_.share(p.value.data(), p.value.size() * sizeof(float)); });
        fx_.visit_buffers([&](std::string_view, auto& t) { sync_.share_buffer(t.data(), t.size() * sizeof(*t.data())); });
    }

    // One stereo frame: RGB8 (H, W, 3) left and right, depth (H, W) of the left view in metres.
    void add(const std::uint8_t* left, const std::uint8_t* right, const float* depth)
    {
        const std::size_t slot = std::size_t(c_[0] % cfg_.batch);
        constexpr float scale = 1.f / 255.f;
        for (std::size_t i = 0; i < pixels * 3; ++i) {
            left_.sample(slot)[i] = float(left[i]) * scale;
            right_.sample(slot)[i] = right ? float(right[i]) * scale : 0.f;
        }
        std::copy_n(depth, pixels, depth_.data() + slot * pixels);
        ++c_[0];
        ++c_[1];
    }

    // One update when `every` frames arrived since the last and the ring is full; returns whether it ran.
    bool step()
    {
        if (c_[1] < cfg_.every || c_[0] < cfg_.batch) return false;
        c_[1] = 0;
        Rng r = rng_.split(c_[2]);
        // Augment copies (this rank's share of the ring: all of it in one process), so the ring keeps
        // the raw frames (a later batch may reuse them).
        const auto [first, last] = sync_.group().share(cfg_.batch);
        const std::size_t m = last - first;
        in_left_.resize(m);
        in_right_.resize(m);
        std::copy_n(left_.sample(first), m * image_shape::size, in_left_.data());
        std::copy_n(right_.sample(first), m * image_shape::size, in_right_.data());
        vision::StereoAugment aug;
        aug.flip = 0.0;  // a flip would mirror the scene the policy must steer in; only colour changes
        aug.jitter = cfg_.jitter;
        Rng r_aug = r.split(0);
        for (std::size_t b = 0; b < m; ++b) aug(in_left_, in_right_, b, r_aug.split(first + b));
        Rng r_dir = r.split(1);
        const float direction = cfg_.bidirectional && r_dir.bernoulli(0.5) ? 1.f : 0.f;
        opt_.set_lr(schedule_(c_[2]));
        opt_.zero_grad();
        Context train{Mode::train, pool_, r.split(2)};
        train.first_sample = first;
        last_loss_ = fx_.loss_and_backward(in_left_, in_right_, depth_.data() + first * pixels, direction, train);
        last_loss_ = sync_.reduce(opt_.params(), m, cfg_.batch, last_loss_);
        opt_.step();
        sync_.after_step();
        ++c_[2];
        loss_[0] += last_loss_;
        loss_[1] += 1;
        return true;
    }

    // Mean loss of the updates since the last call (NaN if none).
    double take_mean_loss()
    {
        const double m = loss_[1] > 0 ? loss_[0] / loss_[1] : NAN;
        loss_ = {0.0, 0.0};
        return m;
    }
    double last_loss() const noexcept { return last_loss_; }
    std::uint64_t updates() const noexcept { return c_[2]; }
    std::uint64_t frames() const noexcept { return c_[0]; }
    double learning_rate() const { return schedule_(c_[2]); }
    optim::AdamW<float>& optimizer() noexcept { return opt_; }

    // The optimizer's moments and everything else a resumed run needs, as named spans.
    template <class F>
    void visit_state(F&& f)
    {
        opt_.visit_state(f);
        f(std::string_view("aux_trainer.left"), std::span<float>(left_.data(), left_.size()));
        f(std::string_view("aux_trainer.right"), std::span<float>(right_.data(), right_.size()));
        f(std::string_view("aux_trainer.depth"), std::span<float>(depth_));
        f(std::string_view("aux_trainer.counters"), std::span<std::uint64_t>(c_));
        f(std::string_view("aux_trainer.loss"), std::span<double>(loss_));
        f(std::string_view("aux_trainer.last_loss"), std::span<double>(&last_loss_, 1));
    }

private:
    Extractor& fx_;
    AuxTrainerConfig cfg_;
    optim::ExponentialLr schedule_;
    optim::AdamW<float> opt_;
    ThreadPool* pool_;
    Rng rng_;
    Tensor<image_shape> left_, right_;   // (batch, H, W, 3) ring of the newest frames, [0, 1]
    std::vector<float> depth_;           // (batch, H, W) metres
    Tensor<image_shape> in_left_, in_right_;
    std::array<std::uint64_t, 3> c_{};     // frames added, frames since the last update, updates
    std::array<double, 2> loss_{};         // sum and count of losses since take_mean_loss()
    double last_loss_ = NAN;
    optim::GradSync sync_;  // one process unless distribute() was called
};

}  // namespace parallax::rl
