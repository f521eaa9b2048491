// python/tests/reference_trajectory.cpp: the reference the binding's tests compare against. It
// drives sim::NavEnv / sim::VecEnv from C++ (no pybind11 anywhere) with actions read from stdin
// and writes every observation, reward and flag as fixed-size binary records.
//   parallax_python_reference nav|vec WORLD RESOLUTION N SEED STEPS OUT [PARAMS_JSON] < actions.f32
// nav: one env (N = 1): a reset(SEED) record, then per step a step record; after an episode ends
//      the k-th new episode starts from Rng(SEED).split(k) with a reset record (the binding's rule).
// vec: VecEnv(N).reset(SEED), then per step N records (auto-reset: the final observation too).
// Record (numpy dtype in python/tests/reference.py): 9 float64 (kind 0 reset / 1 step, reward,
// terminated, truncated, x, y, z, progress, distance to goal), nav and final nav (float32),
// RGB8 left, right and final left frames, float32 depth of the left view.
#include "parallax/core/random.hpp"
#include "parallax/core/thread_pool.hpp"
#include "parallax/io/json_config.hpp"
#include "parallax/sim/nav_env.hpp"
#include "parallax/sim/vec_env.hpp"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

using namespace parallax;

namespace {

template <class Env>
struct Writer {
    std::FILE* f;
    // `info` is the step's (for a VecEnv env that just auto-reset, the ended episode's last step).
    void record(double kind, double reward, bool term, bool trunc, const Env& env, const sim::NavInfo& info, const float* final_nav,
                const float* final_image)
    {
        const auto& s = env.state();
        const double head[9] = {kind, reward, double(term), double(trunc), s.position.x(), s.position.y(), s.position.z(), info.progress,
                                info.distance_to_goal};
        std::fwrite(head, sizeof(double), 9, f);
        std::fwrite(env.observation().nav.data(), sizeof(float), Env::nav_dim, f);
        std::vector<float> fn(Env::nav_dim, 0.f);
        if (final_nav) fn.assign(final_nav, final_nav + Env::nav_dim);
        std::fwrite(fn.data(), sizeof(float), fn.size(), f);
        std::fwrite(env.left_frame().rgb.data(), 1, env.left_frame().rgb.size(), f);
        std::fwrite(env.right_frame().rgb.data(), 1, env.right_frame().rgb.size(), f);
        std::vector<std::uint8_t> fi(env.left_frame().rgb.size(), 0);
        if (final_image)
            for (std::size_t i = 0; i < fi.size(); ++i) fi[i] = std::uint8_t(std::lrint(final_image[i] * 255.f));
        std::fwrite(fi.data(), 1, fi.size(), f);
        std::fwrite(env.left_frame().depth.data(), sizeof(float), env.left_frame().depth.size(), f);
    }
};

template <class Env>
int run(bool vec, std::size_t n, std::uint64_t seed, std::size_t steps, std::FILE* out, const std::string& params_json)
{
    sim::NavEnvParams p = Env::terrain == sim::Terrain::indoor ? sim::NavEnvParams::indoor() : sim::NavEnvParams::outdoor();
    if (!params_json.empty()) io::apply_json_text(p, params_json, "reference params");
    std::vector<typename Env::Action> actions(steps * n);
    if (std::fread(actions.data(), sizeof(float) * 4, actions.size(), stdin) != actions.size()) {
        std::fprintf(stderr, "reference: expected %zu actions on stdin\n", actions.size());
        return 2;
    }
    Writer<Env> w{out};
    if (!vec) {
        Env env(p);
        env.reset(seed);
        w.record(0, 0, false, false, env, env.last().info, nullptr, nullptr);
        std::uint64_t episode = 0;
        for (std::size_t t = 0; t < steps; ++t) {
            if (env.done()) {
                env.reset(Rng(seed).split(++episode));
                w.record(0, 0, false, false, env, env.last().info, nullptr, nullptr);
            }
            const auto& r = env.step(actions[t]);
            w.record(1, r.reward, r.terminated, r.truncated, env, r.info, nullptr, nullptr);
        }
        return 0;
    }
    ThreadPool pool(2);
    sim::VecEnv<Env> envs(n, p, &pool);
    envs.reset(seed);
    for (std::size_t i = 0; i < n; ++i) w.record(0, 0, false, false, envs.env(i), envs.env(i).last().info, nullptr, nullptr);
    for (std::size_t t = 0; t < steps; ++t) {
        envs.step(std::span<const typename Env::Action>(actions.data() + t * n, n));
        for (std::size_t i = 0; i < n; ++i) {
            const auto& tr = envs.transition(i);
            const bool done = envs.done(i);
            w.record(1, tr.reward, tr.terminated, tr.truncated, envs.env(i), tr.info, done ? envs.final_observation(i).nav.data() : nullptr,
                     done ? envs.final_observation(i).image.data() : nullptr);
        }
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv)
{
    if (argc < 8) {
        std::fprintf(stderr, "usage: %s nav|vec indoor|outdoor 64|32 N SEED STEPS OUT [PARAMS_JSON] < actions (float32)\n", argv[0]);
        return 2;
    }
    const std::string mode = argv[1], world = argv[2];
    const int res = std::atoi(argv[3]);
    const std::size_t n = std::strtoull(argv[4], nullptr, 10);
    const std::uint64_t seed = std::strtoull(argv[5], nullptr, 10);
    const std::size_t steps = std::strtoull(argv[6], nullptr, 10);
    const std::string params = argc > 8 ? argv[8] : "";
    std::FILE* out = std::fopen(argv[7], "wb");
    if (!out) {
        std::fprintf(stderr, "reference: cannot write %s\n", argv[7]);
        return 2;
    }
    const bool vec = mode == "vec";
    int rc = 2;
    using sim::NavEnv;
    using sim::Terrain;
    if (world == "indoor" && res == 64) rc = run<NavEnv<Terrain::indoor, 64>>(vec, n, seed, steps, out, params);
    else if (world == "indoor" && res == 32) rc = run<NavEnv<Terrain::indoor, 32>>(vec, n, seed, steps, out, params);
    else if (world == "outdoor" && res == 64) rc = run<NavEnv<Terrain::outdoor, 64>>(vec, n, seed, steps, out, params);
    else if (world == "outdoor" && res == 32) rc = run<NavEnv<Terrain::outdoor, 32>>(vec, n, seed, steps, out, params);
    else std::fprintf(stderr, "reference: unknown world/resolution %s %d\n", world.c_str(), res);
    std::fclose(out);
    return rc;
}
