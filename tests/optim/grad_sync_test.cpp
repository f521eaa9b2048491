#include "parallax/optim/grad_sync.hpp"

#include "parallax/layers/linear.hpp"
#include "parallax/nets/sequential.hpp"

#include "../core/thread_group.hpp"

#include <doctest/doctest.h>

#include <thread>
#include <vector>

using namespace parallax;
using namespace parallax::optim;

using Net = Sequential<Shape<5>, Linear<3>, Linear<70, false>>;

TEST_CASE("GradSync: reduce weights the gradients and the loss by the share and sums them in one collective, list order")
{
    Net net;
    ParamList params(net);
    for (const auto& p : params)
        for (std::size_t i = 0; i < p.size; ++i) p.grad[i] = float(p.offset + i) * 0.5f;  // distinct values per parameter
    // A stand-in for a 2-rank group: the other rank's flat buffer is 1, 2, 3, ... (list order, no padding).
    std::vector<std::vector<float>> seen;
    GradSync sync;
    sync.join({.rank = 0, .size = 2,
               .sum = [&](float* d, std::size_t n) {
                   seen.emplace_back(d, d + n);
                   for (std::size_t i = 0; i < n; ++i) d[i] += float(i + 1);
               },
               .broadcast = [](void*, std::size_t) {},
               .all_gather = [](const void*, void*, std::size_t) {}});
    const double loss = sync.reduce(params, 2, 8, 0.75);  // this rank: 2 of the batch's 8 items
    REQUIRE(seen.size() == 1);                           // one collective for all three parameters and the loss
    REQUIRE(seen[0].size() == params.numel() + 1);
    std::size_t at = 0;
    bool packed = true, summed = true;
    for (const auto& p : params)
        for (std::size_t i = 0; i < p.size; ++i, ++at) {
            packed = packed && seen[0][at] == float(p.offset + i) * 0.5f * 0.25f;
            summed = summed && p.grad[i] == float(p.offset + i) * 0.5f * 0.25f + float(at + 1);
        }
    CHECK(packed);
    CHECK(summed);
    CHECK(seen[0][at] == 0.75f * 0.25f);
    CHECK(loss == doctest::Approx(0.75 * 0.25 + double(at + 1)));

    GradSync alone;  // one process: gradients and loss stay as they are, nothing is called
    net.get<0>().bias.grad.fill(3.f);
    CHECK(alone.reduce(params, 2, 8, 0.75) == 0.75);
    CHECK(net.get<0>().bias.grad[1] == 3.f);
    CHECK_FALSE(alone.group().distributed());
}

TEST_CASE("GradSync: two ranks start from rank 0's state, meet at the batch mean of uneven shares, and keep rank 0's buffers")
{
    test::ThreadGroup group;
    Net nets[2];
    std::vector<float> buffers[2] = {{1.f, 2.f}, {7.f, 8.f}};  // stand-ins for BatchNorm's running statistics
    double losses[2] = {};
    for (int r = 0; r < 2; ++r) {
        nets[r].visit_parameters([&](std::string_view, auto& p) { p.value.fill(float(r + 1)); });
        nets[r].visit_parameters([&](std::string_view, auto& p) { p.grad.fill(r == 0 ? 2.f : 7.f); });  // each share's mean gradient
    }
    auto rank = [&](int r) {
        GradSync sync;
        sync.join(group.rank(r));
        nets[r].visit_parameters([&](std::string_view, auto& p) { sync.share(p.value.data(), p.value.size() * sizeof(float)); });
        sync.share_buffer(buffers[r].data(), buffers[r].size() * sizeof(float));
        ParamList params(nets[r]);
        losses[r] = sync.reduce(params, r == 0 ? 3 : 2, 5, r == 0 ? 1.0 : 6.0);  // rank 0 holds 3 of 5 items, rank 1 two
        buffers[r] = {float(10 * r + 3), float(10 * r + 4)};  // the step changed each rank's buffers differently
        sync.after_step();
    };
    std::thread other(rank, 1);
    rank(0);
    other.join();
    for (int r = 0; r < 2; ++r) {
        CAPTURE(r);
        bool same = true, mean = true;
        nets[r].visit_parameters([&](std::string_view, auto& p) {
            for (std::size_t i = 0; i < p.value.size(); ++i) {
                same = same && p.value.data()[i] == 1.f;                                   // rank 0's parameters
                mean = mean && p.grad.data()[i] == doctest::Approx(3.0 / 5 * 2 + 2.0 / 5 * 7);  // 4.0
            }
        });
        CHECK(same);
        CHECK(mean);
        CHECK(losses[r] == doctest::Approx(3.0 / 5 * 1 + 2.0 / 5 * 6));  // 3.0
        CHECK(buffers[r] == std::vector<float>{3.f, 4.f});             // rank 0's, after the step
    }
}
