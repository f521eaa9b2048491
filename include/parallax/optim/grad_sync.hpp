// parallax/optim/grad_sync.hpp: what a data-parallel trainer does around its optimizer step.
//
// One object per trainer holds the group (core/data_parallel.hpp), the model's buffers and a flat
// scratch, and does the three things every data-parallel trainer does (PyTorch DDP's defaults):
// start every rank from rank 0's parameters and buffers; after backward, replace the gradients and the
// loss of this rank's share of the batch by the group's batch means; after the step, copy rank 0's
// buffers (BatchNorm's running statistics) to every rank. A group of one process does nothing.
//   sync.join(dp);  net.visit_parameters(... sync.share(data, bytes) ...);  ... sync.share_buffer(data, bytes) ...
//   loss = sync.reduce(opt.params(), mine, batch, loss);  opt.step();  sync.after_step();
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/data_parallel.hpp"
#include "parallax/optim/param_list.hpp"

#include <algorithm>
#include <cstddef>
#include <utility>
#include <vector>

namespace parallax::optim {

class GradSync {
public:
    const DataParallel& group() const noexcept { return dp_; }

    // From here on, one rank of `dp`; forgets the buffers of an earlier group.
    void join(DataParallel dp)
    {
        dp.validate();
        dp_ = std::move(dp);
        buffers_.clear();
    }

    // A parameter's bytes: rank 0's now, on every rank.
    void share(void* data, std::size_t bytes) const
    {
        if (dp_.distributed()) dp_.broadcast(data, bytes);
    }

    // A buffer's bytes: rank 0's now and after every step, on every rank.
    void share_buffer(void* data, std::size_t bytes)
    {
        if (!dp_.distributed()) return;
        dp_.broadcast(data, bytes);
        buffers_.emplace_back(data, bytes);
    }

    // After backward on this rank's `mine` of the batch's `batch` items, with `loss` and the gradients
    // means over those items: both become the means over the whole batch, the same bits on every rank
    // (each rank's weighted by mine / batch, then summed through one flat buffer in `params`' order, so
    // one collective per step whatever the number of parameters). Returns the batch's loss.
    double reduce(const ParamList<float>& params, std::size_t mine, std::size_t batch, double loss)
    {
        if (!dp_.distributed()) return loss;
        const float w = float(mine) / float(batch);
        flat_.resize(params.numel() + 1);
        std::size_t at = 0;
        for (const auto& p : params)
            for (std::size_t i = 0; i < p.size; ++i) flat_[at++] = p.grad[i] * w;
        flat_[at] = float(loss) * w;  // the loss rides along: still one collective
        dp_.sum(flat_.data(), flat_.size());
        at = 0;
        for (const auto& p : params) {
            std::copy_n(flat_.data() + at, p.size, p.grad);
            at += p.size;
        }
        return flat_[at];
    }

    // After the optimizer step: rank 0's buffers on every rank (DDP's broadcast_buffers).
    void after_step() const
    {
        for (const auto& [data, bytes] : buffers_) dp_.broadcast(data, bytes);
    }

private:
    DataParallel dp_;                                     // one process until join()
    std::vector<std::pair<void*, std::size_t>> buffers_;  // distributed: broadcast after every step
    std::vector<float> flat_;                             // distributed: the gradients, then the loss
};

}  // namespace parallax::optim
