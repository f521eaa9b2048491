// parallax/vision/view_synthesis_trainer.hpp: bidirectional stereo view-synthesis training (SPEC §2) for
// any of the four nets, and its held-out evaluation (SPEC §3.1).
//
// A step: the next batch of the epoch's shuffled order (a short last batch is topped up by repeating
// pairs, as the thesis code), flip+swap and colour jitter per pair, data grafting across the batch when
// enabled (Decision 6, off by default), ONE direction for the batch
// (0: left in, right out; 1: right in, left out; Decision 7), lr = warmup-cosine(t) set before the step
// as main.py does, forward, loss (Smooth L1 by default), backward, AdamW on decay / no-decay groups.
// Everything random is a function of (seed, step), so a run resumed from a checkpoint (model, AdamW
// state, RNG, counters) gives the same numbers as one that never stopped, at the same thread count.
//
// Data parallel (`distribute`, core/data_parallel.hpp): the step's batch is shared out across the
// group, each rank loads, augments and runs only its share (noise drawn per global pair), gradients
// are summed in one all-reduce of a flat buffer, and every rank takes the same AdamW step. The result
// is the one-process step up to the order of the gradient additions, except for BatchNorm, whose batch
// statistics are each rank's own (PyTorch DDP without SyncBatchNorm); its running statistics are
// rank 0's, broadcast after every step (DDP's broadcast_buffers). Rank 0 alone writes checkpoints;
// every rank loads the same file.
//   parallax::vision::ViewSynthesisTrainer trainer(net, options, train.size(), seed, &pool);
//   trainer.distribute(parallax::dist::data_parallel(world));   // optional: under mpirun
//   while (trainer.step() < trainer.total_steps()) trainer.train_step(train);   // train: a StereoLoader
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/context.hpp"
#include "parallax/core/data_parallel.hpp"
#include "parallax/core/random.hpp"
#include "parallax/core/tensor.hpp"
#include "parallax/core/thread_pool.hpp"
#include "parallax/io/checkpoint.hpp"
#include "parallax/optim/adamw.hpp"
#include "parallax/optim/grad_sync.hpp"
#include "parallax/optim/losses.hpp"
#include "parallax/optim/param_groups.hpp"
#include "parallax/optim/schedule.hpp"
#include "parallax/vision/augment.hpp"
#include "parallax/vision/image.hpp"
#include "parallax/vision/psnr.hpp"
#include "parallax/vision/ssim.hpp"

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <numeric>
#include <span>
#include <string_view>
#include <type_traits>
#include <vector>

namespace parallax::vision {

// The common API of CnnUNet, CnnEncoderDecoder, SwinUNet and SwinEncoderDecoder (and test stand-ins).
template <class N>
concept ViewSynthesisNet =
    requires { typename N::in_shape; typename N::out_shape; typename N::value_type; typename N::Cache; } &&
    std::is_same_v<typename N::in_shape, typename N::out_shape> &&
    requires(N& n, const N& cn, const Tensor<typename N::in_shape, typename N::value_type>& x, typename N::value_type d,
             Tensor<typename N::out_shape, typename N::value_type>& y, const Tensor<typename N::out_shape, typename N::value_type>& dy,
             typename N::Cache& c, Context& ctx) {
        cn.forward(x, d, y, c, ctx);
        n.backward(x, d, y, dy, c, ctx);
        n.visit_parameters([](std::string_view, auto&) {});
    };

struct ViewSynthesisTrainOptions {
    std::size_t batch = 8;
    std::size_t epochs = 50;         // T = epochs * steps_per_epoch (simulation config: 50 / 10)
    std::size_t warmup_epochs = 10;  // W = warmup_epochs * steps_per_epoch
    optim::AdamWOptions adamw{.lr = 5e-4, .beta1 = 0.9, .beta2 = 0.999, .eps = 1e-8, .weight_decay = 0.05};
    double warmup_lr = 5e-7, min_lr = 5e-6;  // the schedule's base lr is adamw.lr
    bool shifted_cosine = false;             // false: timm warmup_prefix=False, as the thesis code
    optim::LossConfig loss;                  // Smooth L1, beta 1 (Decision 3)
    StereoAugment augment;
    DataGraft graft;                         // Decision 6: off, as main.py
    bool bidirectional = true;               // false: always left -> right (direction 0)

    template <class V>
    void fields(V& v)
    {
        v("batch", batch), v("epochs", epochs), v("warmup_epochs", warmup_epochs), v("adamw", adamw);
        v("warmup_lr", warmup_lr), v("min_lr", min_lr), v("shifted_cosine", shifted_cosine), v("loss", loss);
        v("augment", augment), v("graft", graft), v("bidirectional", bidirectional);
    }
};

template <ViewSynthesisNet Net>
class ViewSynthesisTrainer {
public:
    using T = typename Net::value_type;
    using image_shape = typename Net::in_shape;
    using Images = Tensor<image_shape, T>;

    struct StepResult {
        double loss = 0, lr = 0;
        int direction = 0;
    };

    ViewSynthesisTrainer(Net& net, const ViewSynthesisTrainOptions& o, std::size_t train_size, std::uint64_t seed,
                         ThreadPool* pool = nullptr)
        : net_(net), o_(o), train_size_(train_size), rng_(seed), pool_(pool),
          opt_(net, o.adamw, optim::weight_decay_groups(), pool)
    {
        PARALLAX_ASSERT(o.batch > 0 && train_size > 0, "parallax::vision::ViewSynthesisTrainer: batch and training set must be non-empty");
        PARALLAX_ASSERT(o.epochs > 0 && o.warmup_epochs <= o.epochs,
                        "parallax::vision::ViewSynthesisTrainer: need epochs > 0 and warmup_epochs <= epochs");
        schedule_ = {.base_lr = o.adamw.lr, .warmup_lr = o.warmup_lr, .min_lr = o.min_lr,
                     .warmup_steps = o.warmup_epochs * steps_per_epoch(), .total_steps = total_steps(), .shifted = o.shifted_cosine};
        opt_.set_lr(schedule_(0));
    }

    std::size_t steps_per_epoch() const noexcept { return (train_size_ + o_.batch - 1) / o_.batch; }
    std::uint64_t total_steps() const noexcept { return o_.epochs * steps_per_epoch(); }
    std::uint64_t step() const noexcept { return step_; }  // steps taken
    std::size_t epoch() const noexcept { return std::size_t(step_ / steps_per_epoch()); }
    const optim::WarmupCosineLr& schedule() const noexcept { return schedule_; }
    optim::AdamW<T>& optimizer() noexcept { return opt_; }
    Net& net() noexcept { return net_; }
    const DataParallel& group() const noexcept { return sync_.group(); }

    // Trains as one rank of `dp` from here on, starting from rank 0's parameters and buffers (broadcast
    // now, so every rank starts from the same bits). Each rank needs at least one pair of the batch.
    void distribute(DataParallel dp)
    {
        PARALLAX_ASSERT(std::size_t(dp.size) <= o_.batch, "parallax::vision::ViewSynthesisTrainer::distribute: more ranks than pairs in a batch");
        PARALLAX_ASSERT((!dp.distributed() || std::is_same_v<T, float>), "parallax::vision::ViewSynthesisTrainer::distribute: float nets only");
        sync_.join(std::move(dp));
        const auto refs = io::state_refs(net_);
        for (std::size_t i = 0; i < refs.size(); ++i) {  // parameters first, then buffers
            if (i < opt_.params().size()) sync_.share(refs[i].data, refs[i].bytes);
            else sync_.share_buffer(refs[i].data, refs[i].bytes);
        }
    }

    // Training-set positions of step t's batch: epoch t / N's permutation, batch t % N, wrapping at its end.
    std::vector<std::size_t> batch_indices(std::uint64_t t) const
    {
        const std::size_t e = std::size_t(t / steps_per_epoch()), j = std::size_t(t % steps_per_epoch());
        if (e != perm_epoch_) {
            perm_.resize(train_size_);
            std::iota(perm_.begin(), perm_.end(), std::size_t{0});
            Rng r = rng_.split(0).split(e);
            r.shuffle(perm_.begin(), perm_.end());
            perm_epoch_ = e;
        }
        std::vector<std::size_t> out(o_.batch);
        for (std::size_t i = 0; i < o_.batch; ++i) out[i] = perm_[(j * o_.batch + i) % train_size_];
        return out;
    }

    // Loads the next batch (this rank's share of it) from `data` (anything with load_batch(indices,
    // left, right, pool)) and trains on it.
    template <class Loader>
    StepResult train_step(const Loader& data)
    {
        const auto ks = batch_indices(step_);
        const auto [first, last] = group().share(ks.size());
        data.load_batch(std::span<const std::size_t>(ks.data() + first, last - first), left_, right_, pool_);
        return train_step(left_, right_);
    }

    // One step on a loaded batch (distributed: this rank's share of it); left and right are augmented in place.
    StepResult train_step(Images& left, Images& right)
    {
        PARALLAX_ASSERT(left.batch() == right.batch() && left.batch() > 0,
                        "parallax::vision::ViewSynthesisTrainer: left and right must hold the same non-empty batch");
        const auto [first, last] = group().share(o_.batch);
        PARALLAX_ASSERT(!group().distributed() || left.batch() == last - first,
                        "parallax::vision::ViewSynthesisTrainer: a distributed step takes this rank's share of the batch");
        const Rng r = rng_.split(1).split(step_);
        const Rng r_aug = r.split(0);
        parallel_for(pool_, left.batch(), [&, first = first](std::size_t b0, std::size_t b1) {
            for (std::size_t b = b0; b < b1; ++b) o_.augment(left, right, b, r_aug.split(first + b));
        });
        if (o_.graft.enabled) o_.graft(left, right, r.split(3));
        StepResult s;
        Rng r_dir = r.split(1);
        s.direction = o_.bidirectional ? int(r_dir.below(2)) : 0;
        const Images& input = s.direction == 0 ? left : right;
        const Images& target = s.direction == 0 ? right : left;
        s.lr = schedule_(step_);
        opt_.set_lr(s.lr);
        Context ctx{Mode::train, pool_, r.split(2)};
        ctx.first_sample = first;
        const T dir = T(s.direction);
        net_.forward(input, dir, pred_, cache_, ctx);
        s.loss = o_.loss(pred_, target, &dpred_);
        net_.backward(input, dir, pred_, dpred_, cache_, ctx);
        if constexpr (std::is_same_v<T, float>) s.loss = sync_.reduce(opt_.params(), left.batch(), o_.batch, s.loss);
        opt_.step();
        opt_.zero_grad();
        sync_.after_step();
        ++step_;
        return s;
    }

    // Model (parameters and buffers), AdamW state, RNG and counters; atomic. `metadata` is stored as given.
    // Distributed, rank 0 writes and the others return (every rank holds the same state).
    void save(const std::filesystem::path& path, io::Json metadata = io::Json::object())
    {
        if (!group().root()) return;
        io::CheckpointExtras x;
        metadata["step"] = step_;
        x.metadata = std::move(metadata);
        x.put("trainer.step", step_);
        x.put("trainer.rng", rng_.state());
        x.put("trainer.train_size", std::uint64_t(train_size_));
        x.put("trainer.batch", std::uint64_t(o_.batch));
        io::save_checkpoint(path, net_, opt_, x);
    }

    // Restores what save wrote; the run then continues exactly. Returns the stored metadata. A checkpoint
    // of another training-set size or batch (another schedule and order) is an error, after the load.
    io::Json load(const std::filesystem::path& path)
    {
        const std::string src = path.string();
        io::CheckpointExtras x = io::load_checkpoint(path, net_, opt_);
        const auto n = x.get<std::uint64_t>("trainer.train_size", src), b = x.get<std::uint64_t>("trainer.batch", src);
        if (n != train_size_ || b != o_.batch)
            throw io::Error("shape", src, "the checkpoint was made with " + std::to_string(n) + " training pairs in batches of " +
                                              std::to_string(b) + ", this run has " + std::to_string(train_size_) + " in batches of " +
                                              std::to_string(o_.batch));
        step_ = x.get<std::uint64_t>("trainer.step", src);
        rng_.set_state(x.get<Rng::State>("trainer.rng", src));
        perm_epoch_ = std::size_t(-1);
        opt_.set_lr(schedule_(step_));
        return x.metadata;
    }

private:
    Net& net_;
    ViewSynthesisTrainOptions o_;
    std::size_t train_size_;
    Rng rng_;
    ThreadPool* pool_;
    optim::AdamW<T> opt_;
    optim::WarmupCosineLr schedule_;
    std::uint64_t step_ = 0;
    mutable std::vector<std::size_t> perm_;
    mutable std::size_t perm_epoch_ = std::size_t(-1);
    Images left_, right_, pred_, dpred_;
    typename Net::Cache cache_;
    optim::GradSync sync_;  // one process unless distribute() was called
};

struct ViewSynthesisEvalOptions {
    std::size_t images = 0;   // first N pairs of the split; 0: all
    std::size_t batch = 8;    // inference mode only; train mode runs one image at a time, as the code
    bool train_mode = false;  // Decision 4: true reproduces the code's evaluation (batch statistics, DropPath on)
    bool left_to_right_only = false;  // every pair left -> right, the one direction a net trained without the token knows

    template <class V>
    void fields(V& v)
    {
        v("images", images), v("batch", batch), v("train_mode", train_mode), v("left_to_right_only", left_to_right_only);
    }
};

struct ViewSynthesisMetrics {
    std::size_t images = 0;
    double psnr = 0, ssim = 0;  // means over images, torchmetrics semantics (SPEC §3.1)
};

// Pair k is predicted in direction k % 2 (left -> right for even k), as main.py's validation alternates
// (or left -> right throughout with o.left_to_right_only).
// `on_image(k, direction, input, target, prediction, b)` sees every prediction (sample b of the tensors),
// e.g. to save a few as PNG. Train-mode evaluation updates BatchNorm running statistics, as the code's does.
template <ViewSynthesisNet Net, class Loader, class OnImage>
ViewSynthesisMetrics evaluate_view_synthesis(const Net& net, const Loader& data, const ViewSynthesisEvalOptions& o, ThreadPool* pool,
                                             Rng rng, OnImage&& on_image)
{
    using Images = Tensor<typename Net::in_shape, typename Net::value_type>;
    const std::size_t n = o.images ? std::min(o.images, data.size()) : data.size();
    const std::size_t batch = o.train_mode ? 1 : std::max<std::size_t>(o.batch, 1);
    Images left, right, pred;
    typename Net::Cache cache;
    std::vector<double> psnr(n), ssim(n);
    for (int direction = 0; direction < 2; ++direction) {
        std::vector<std::size_t> ks;
        for (std::size_t k = 0; k < n; ++k)
            if ((o.left_to_right_only ? 0 : int(k % 2)) == direction) ks.push_back(k);
        for (std::size_t first = 0; first < ks.size(); first += batch) {
            const std::span<const std::size_t> chunk(ks.data() + first, std::min(batch, ks.size() - first));
            data.load_batch(chunk, left, right, pool);
            const Images& input = direction == 0 ? left : right;
            const Images& target = direction == 0 ? right : left;
            Context ctx{o.train_mode ? Mode::train : Mode::eval, pool, rng.split(chunk[0])};
            net.forward(input, typename Net::value_type(direction), pred, cache, ctx);
            parallel_for(pool, chunk.size(), [&](std::size_t b0, std::size_t b1) {
                for (std::size_t b = b0; b < b1; ++b) {
                    const auto p = view_of(pred, b);
                    const auto t = view_of(target, b);
                    psnr[chunk[b]] = vision::psnr(p, t);
                    ssim[chunk[b]] = vision::ssim(p, t);
                }
            });
            for (std::size_t b = 0; b < chunk.size(); ++b) on_image(chunk[b], direction, input, target, pred, b);
        }
    }
    ViewSynthesisMetrics m;
    m.images = n;
    for (std::size_t k = 0; k < n; ++k) m.psnr += psnr[k] / double(n), m.ssim += ssim[k] / double(n);
    return m;
}

template <ViewSynthesisNet Net, class Loader>
ViewSynthesisMetrics evaluate_view_synthesis(const Net& net, const Loader& data, const ViewSynthesisEvalOptions& o, ThreadPool* pool, Rng rng)
{
    return evaluate_view_synthesis(net, data, o, pool, rng, [](auto&&...) {});
}

}  // namespace parallax::vision
