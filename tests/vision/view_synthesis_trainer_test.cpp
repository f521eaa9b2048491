#include "parallax/vision/view_synthesis_trainer.hpp"

#include "tiny_vs_net.hpp"

#include "../core/thread_group.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <filesystem>
#include <set>
#include <thread>

using namespace parallax;

namespace {

constexpr std::size_t side = 16;
using Net = test::TinyVsNet<side, side>;
using Img = Shape<side, side, 3>;

using MemoryPairs = test::MemoryPairs<side>;

vision::ViewSynthesisTrainOptions small_options() { return test::small_vs_options(4); }

std::vector<float> parameters_of(Net& net)
{
    std::vector<float> out;
    net.visit_parameters([&](std::string_view, auto& p) { out.insert(out.end(), p.value.begin(), p.value.end()); });
    net.visit_buffers([&](std::string_view, auto& t) { out.insert(out.end(), t.begin(), t.end()); });
    return out;
}

}  // namespace

TEST_CASE("view synthesis trainer: epochs are permutations, the short last batch wraps, the lr follows the schedule")
{
    static_assert(vision::ViewSynthesisNet<Net>);
    Rng init(1);
    Net net;
    net.init(init);
    const MemoryPairs data(10);
    vision::ViewSynthesisTrainer trainer(net, small_options(), data.size(), 5);
    CHECK(trainer.steps_per_epoch() == 3);  // ceil(10 / 4)
    CHECK(trainer.total_steps() == 9);
    for (std::uint64_t e = 0; e < 3; ++e) {
        std::vector<std::size_t> all;
        for (std::uint64_t j = 0; j < 3; ++j) {
            const auto ks = trainer.batch_indices(e * 3 + j);
            REQUIRE(ks.size() == 4);
            all.insert(all.end(), ks.begin(), ks.end());
        }
        const std::set<std::size_t> first10(all.begin(), all.begin() + 10);
        CHECK(first10.size() == 10);        // every pair once per epoch
        CHECK(all[10] == all[0]);           // then the order wraps to top the batch up
        CHECK(all[11] == all[1]);
    }
    CHECK(trainer.batch_indices(0) != trainer.batch_indices(3));  // a new order each epoch

    const optim::WarmupCosineLr want{.base_lr = 1e-2, .warmup_lr = 1e-3, .min_lr = 1e-4, .warmup_steps = 3, .total_steps = 9};
    for (std::uint64_t t = 0; t < 9; ++t) {
        const auto s = trainer.train_step(data);
        CHECK(s.lr == doctest::Approx(want(t)).epsilon(1e-12));
        CHECK(trainer.optimizer().lr(0) == s.lr);
        CHECK(trainer.optimizer().lr(1) == s.lr);
    }
    CHECK(trainer.step() == 9);
    CHECK(trainer.optimizer().weight_decay(0) == 0.05);  // decay group
    CHECK(trainer.optimizer().weight_decay(1) == 0.0);   // biases, BN and the 1-D token
    CHECK(trainer.optimizer().group_of(trainer.optimizer().params().find("token")) == 1);
    CHECK(trainer.optimizer().group_of(trainer.optimizer().params().find("conv.weight")) == 0);
}

TEST_CASE("view synthesis trainer: the loss is the net's Smooth L1 in the drawn direction (input and target swap)")
{
    Rng init(2);
    Net net;
    net.init(init);
    const MemoryPairs data(8);
    auto o = small_options();
    o.augment.flip = 0, o.augment.jitter = 0;  // so the batch is exactly what the loader gives
    vision::ViewSynthesisTrainer trainer(net, o, data.size(), 6);
    std::set<int> seen;
    for (int t = 0; t < 12; ++t) {
        Tensor<Img> l, r, pred;
        data.load_batch(trainer.batch_indices(trainer.step()), l, r, nullptr);
        Net copy = net;  // the same weights and BN state, evaluated independently in both directions
        double loss[2];
        for (int d = 0; d < 2; ++d) {
            Net::Cache c;
            Context ctx{Mode::train};
            Net probe = copy;
            probe.forward(d == 0 ? l : r, float(d), pred, c, ctx);
            loss[d] = optim::smooth_l1_loss(pred, d == 0 ? r : l);
        }
        CHECK(loss[0] != loss[1]);
        const auto s = trainer.train_step(data);
        seen.insert(s.direction);
        CHECK(s.loss == doctest::Approx(loss[s.direction]).epsilon(1e-6));
    }
    CHECK(seen.size() == 2);  // both directions are drawn

    o.bidirectional = false;
    vision::ViewSynthesisTrainer one_way(net, o, data.size(), 6);
    for (int t = 0; t < 6; ++t) CHECK(one_way.train_step(data).direction == 0);
}

TEST_CASE("view synthesis trainer: training lowers the held-out error")
{
    Rng init(3);
    Net net;
    net.init(init);
    const MemoryPairs train(16), test(6, 77);
    auto o = small_options();
    o.epochs = 40;
    o.warmup_epochs = 2;
    o.adamw.lr = 3e-2;
    o.augment.flip = 0;  // flipping turns the 1-px shift around; keep the task fixed
    ThreadPool pool(2);
    vision::ViewSynthesisTrainer trainer(net, o, train.size(), 7, &pool);
    const vision::ViewSynthesisEvalOptions eo;
    const auto before = vision::evaluate_view_synthesis(net, test, eo, &pool, Rng(1));
    while (trainer.step() < trainer.total_steps()) trainer.train_step(train);
    const auto after = vision::evaluate_view_synthesis(net, test, eo, &pool, Rng(1));
    CHECK(after.images == 6);
    CHECK(after.psnr > before.psnr + 3);
    CHECK(after.ssim > before.ssim);
}

TEST_CASE("view synthesis trainer: a resumed run gives bit-identical numbers to an uninterrupted one")
{
    const MemoryPairs data(10);
    const auto o = small_options();  // flip and jitter on, both directions, epochs cross at step 3 and 6
    ThreadPool pool(2);
    const auto file = std::filesystem::temp_directory_path() / "parallax_vs_trainer_test.ckpt";

    Rng init(4);
    Net a;
    a.init(init);
    Net b = a;
    std::vector<double> la, lb;
    vision::ViewSynthesisTrainer ta(a, o, data.size(), 42, &pool);
    for (int t = 0; t < 8; ++t) la.push_back(ta.train_step(data).loss);

    {
        vision::ViewSynthesisTrainer tb(b, o, data.size(), 42, &pool);
        for (int t = 0; t < 4; ++t) lb.push_back(tb.train_step(data).loss);
        tb.save(file, {{"note", "test"}});
    }
    Rng other(99);
    Net c;
    c.init(other);  // different weights: the load must overwrite every one
    vision::ViewSynthesisTrainer tc(c, o, data.size(), /*seed, replaced by the checkpoint's*/ 1, &pool);
    const auto meta = tc.load(file);
    CHECK(meta.at("step") == 4);
    CHECK(meta.at("note") == "test");
    CHECK(tc.step() == 4);
    for (int t = 4; t < 8; ++t) lb.push_back(tc.train_step(data).loss);
    for (int t = 0; t < 8; ++t) CHECK(la[std::size_t(t)] == lb[std::size_t(t)]);
    CHECK(parameters_of(a) == parameters_of(c));

    // Another training-set size means another schedule and order: refused, naming the file.
    vision::ViewSynthesisTrainer td(c, o, 11, 42, &pool);
    CHECK_THROWS_AS(td.load(file), io::Error);
    std::filesystem::remove(file);
}

TEST_CASE("view synthesis evaluation: direction k % 2 (or left -> right only), means of per-image PSNR and SSIM, every prediction reported")
{
    Rng init(5);
    Net net;
    net.init(init);
    const MemoryPairs test(5);
    ThreadPool pool(2);
    std::vector<int> dir(5, -1);
    vision::ViewSynthesisEvalOptions eo;
    eo.batch = 2;
    const auto m = vision::evaluate_view_synthesis(net, test, eo, &pool, Rng(1),
                                                   [&](std::size_t k, int d, const auto&, const auto&, const auto&, std::size_t) { dir[k] = d; });
    CHECK(dir == std::vector<int>{0, 1, 0, 1, 0});
    // Pair k alone through the net in direction d: (PSNR, SSIM) against its target.
    auto one = [&](std::size_t k, int d) {
        Tensor<Img> l(1), r(1), pred;
        std::copy_n(test.left.sample(k), Img::size, l.data());
        std::copy_n(test.right.sample(k), Img::size, r.data());
        Net::Cache c;
        Context ctx{Mode::eval};
        net.forward(d == 0 ? l : r, float(d), pred, c, ctx);
        const auto& target = d == 0 ? r : l;
        return std::pair{vision::psnr(vision::view_of(pred), vision::view_of(target)), vision::ssim(vision::view_of(pred), vision::view_of(target))};
    };
    double psnr = 0, ssim = 0;
    for (std::size_t k = 0; k < 5; ++k) {
        const auto [p, q] = one(k, int(k % 2));
        psnr += p / 5, ssim += q / 5;
    }
    CHECK(m.images == 5);
    CHECK(m.psnr == doctest::Approx(psnr).epsilon(1e-9));
    CHECK(m.ssim == doctest::Approx(ssim).epsilon(1e-9));

    // A net trained in one direction is scored in that one: every pair left -> right.
    auto l2r = eo;
    l2r.left_to_right_only = true;
    std::fill(dir.begin(), dir.end(), -1);
    const auto ml = vision::evaluate_view_synthesis(net, test, l2r, &pool, Rng(1),
                                                    [&](std::size_t k, int d, const auto&, const auto&, const auto&, std::size_t) { dir[k] = d; });
    CHECK(dir == std::vector<int>{0, 0, 0, 0, 0});
    double psnr_l = 0;
    for (std::size_t k = 0; k < 5; ++k) psnr_l += one(k, 0).first / 5;
    CHECK(ml.psnr == doctest::Approx(psnr_l).epsilon(1e-9));
    CHECK(ml.psnr != doctest::Approx(m.psnr));

    eo.images = 3;
    eo.train_mode = true;  // batch statistics of one image: different numbers, same count
    const auto mt = vision::evaluate_view_synthesis(net, test, eo, &pool, Rng(1));
    CHECK(mt.images == 3);
    CHECK(mt.psnr != doctest::Approx(m.psnr));
}

TEST_CASE("view synthesis trainer: 2 data-parallel ranks take the one-process steps, to the order of the additions")
{
    // Ranks on two threads (tests/core/thread_group.hpp; tests/dist runs the same over MPI). A net whose
    // samples meet only in the loss: each rank's share of the batch, augmented per global pair, weighted
    // gradients summed in rank order; only the order of the per-pair gradient additions differs.
    using Plain = test::TinyVsNet<side, side, float, false>;
    const MemoryPairs data(12);
    auto options = small_options();
    options.batch = 6;
    auto train = [&](Plain& net, const DataParallel* dp, std::vector<double>& losses) {
        Rng init(3);
        net.init(init);
        vision::ViewSynthesisTrainer trainer(net, options, data.size(), 11);
        if (dp) trainer.distribute(*dp);
        while (trainer.step() < 5) losses.push_back(trainer.train_step(data).loss);
    };
    Plain one, r0, r1;
    std::vector<double> l_one, l0, l1;
    train(one, nullptr, l_one);
    test::ThreadGroup group;
    std::thread other([&] {
        const DataParallel dp = group.rank(1);
        train(r1, &dp, l1);
    });
    const DataParallel dp = group.rank(0);
    train(r0, &dp, l0);
    other.join();
    auto values = [](Plain& n) {
        std::vector<float> v;
        n.visit_parameters([&](std::string_view, auto& p) { v.insert(v.end(), p.value.begin(), p.value.end()); });
        return v;
    };
    const auto a = values(one), b = values(r0), c = values(r1);
    CHECK(b == c);  // every rank the same bits
    CHECK(l0 == l1);
    double worst = 0, worst_loss = 0;
    for (std::size_t i = 0; i < a.size(); ++i) worst = std::max(worst, double(std::abs(a[i] - b[i])));
    for (std::size_t i = 0; i < l_one.size(); ++i) worst_loss = std::max(worst_loss, std::abs(l_one[i] - l0[i]) / l_one[i]);
    CHECK(worst <= 1e-6);
    CHECK(worst_loss <= 1e-6);
    Plain untouched;
    Rng init(3);
    untouched.init(init);
    const auto u = values(untouched);
    double moved = 0;
    for (std::size_t i = 0; i < a.size(); ++i) moved = std::max(moved, double(std::abs(a[i] - u[i])));
    CHECK(moved >= 1e-3);  // the comparison is of trained nets
}
