// bench/sim: full navigation-environment steps per second (0.1 s of flight = 40 sub-steps of the
// cascade, collision checks every sub-step, the 64x64 stereo render, observation assembly), one
// env on one core and a VecEnv on the pool. The baseline is the two 64x64 renders alone, so the
// table shows what the simulator adds to rendering. Target: >= 2,000 env steps/s per core.
// Usage: nav_env_bench [threads] [runs]
#include "bench.hpp"

#include "parallax/core/thread_pool.hpp"
#include "parallax/sim/nav_env.hpp"
#include "parallax/sim/vec_env.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <vector>

using namespace parallax;
using namespace parallax::sim;

namespace {
double thread_seconds()
{
    timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}
template <class F>
double median_cpu_seconds(int runs, F&& f)
{
    std::vector<double> t;
    f();
    for (int i = 0; i < runs; ++i) {
        const double a = thread_seconds();
        f();
        t.push_back(thread_seconds() - a);
    }
    std::sort(t.begin(), t.end());
    return t[t.size() / 2];
}
IndoorNavEnv::Action policy(Rng& r) { return {r.uniform(0.5f, 3.f), r.uniform(-1.f, 1.f), r.uniform(-0.3f, 0.3f), r.uniform(-0.5f, 0.5f)}; }
}  // namespace

int main(int argc, char** argv)
{
    bench::help(argc, argv, "nav_env_bench: full navigation-environment steps per second, one env on one core and a VecEnv on the pool, against the two 64x64 renders alone.\nusage: nav_env_bench [threads] [runs]\n");
    const std::size_t threads = argc > 1 ? std::strtoul(argv[1], nullptr, 10) : default_thread_count();
    const int runs = argc > 2 ? std::atoi(argv[2]) : 5;
    bench::print_machine("sim NavEnv: environment steps per second (10 Hz step, 64x64 stereo render)");

    const int steps = 2000;
    struct Row { const char* name; double wall, cpu; long count; };
    std::vector<Row> rows;
    auto time = [&](const char* name, long count, auto&& f) {
        rows.push_back({name, bench::median_seconds(runs, f), median_cpu_seconds(runs, f), count});
    };

    // Baseline: the renders alone, along a typical flight path.
    {
        IndoorNavEnv env;
        env.reset(3);
        std::vector<MultirotorState> path;
        Rng r(1);
        for (int i = 0; i < 200; ++i) {
            path.push_back(env.state());
            if (env.done()) env.reset(std::uint64_t(i));
            else env.step(policy(r));
        }
        env.reset(3);
        render::RenderTarget l(64, 64), rt(64, 64);
        time("baseline: 2 renders 64x64 (left + right)", steps, [&] {
            for (int i = 0; i < steps; ++i) {
                const MultirotorState& s = path[std::size_t(i) % path.size()];
                const Eigen::Quaternionf q = s.attitude.cast<float>();
                const Eigen::Vector3f p = s.position.cast<float>();
                render::draw(env.episode().world.scene, env.rig().left(q, p), l);
                render::draw(env.episode().world.scene, env.rig().right(q, p), rt);
            }
        });
    }
    // Steps only: episode resets (a new map each) are timed on their own below, so a policy that
    // crashes often does not hide the step cost.
    long resets = 0;
    for (bool right : {true, false}) {
        NavEnvParams p;
        p.render_right = right;
        IndoorNavEnv env(p);
        Rng r(2);
        std::uint64_t seed = 0;
        env.reset(seed);
        std::vector<double> wall, cpu;
        for (int run = 0; run <= runs; ++run) {
            double w = 0, c = 0;
            for (int i = 0; i < steps; ++i) {
                if (env.done()) {
                    env.reset(++seed);
                    ++resets;
                }
                const auto a = policy(r);
                const auto w0 = std::chrono::steady_clock::now();
                const double c0 = thread_seconds();
                env.step(a);
                c += thread_seconds() - c0;
                w += std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
            }
            if (run == 0) continue;  // warm-up
            wall.push_back(w);
            cpu.push_back(c);
        }
        std::sort(wall.begin(), wall.end());
        std::sort(cpu.begin(), cpu.end());
        rows.push_back({right ? "NavEnv::step, stereo (left + right)" : "NavEnv::step, left only", wall[wall.size() / 2],
                        cpu[cpu.size() / 2], steps});
    }
    {
        IndoorNavEnv env;
        std::uint64_t seed = 100;
        time("NavEnv::reset (new map + first render)", 50, [&] { for (int i = 0; i < 50; ++i) env.reset(++seed); });
    }

    std::printf("%-46s %14s %14s\n", "1 thread", "per wall s", "per CPU s");
    for (const Row& row : rows) std::printf("%-46s %14.0f %14.0f\n", row.name, row.count / row.wall, row.count / row.cpu);
    std::printf("# stereo step / renders alone: x%.2f CPU time (the simulator's share); target >= 2000 stereo steps/s per core\n",
                (rows[1].cpu / rows[1].count) / (rows[0].cpu / rows[0].count));
    std::printf("# (%ld episode resets happened between the timed steps)\n", resets);

    ThreadPool pool(threads);
    const std::size_t n = 4 * pool.size();
    VecEnv<IndoorNavEnv> envs(n, NavEnvParams::indoor(), &pool);
    envs.reset(9);
    std::vector<IndoorNavEnv::Action> actions(n);
    Rng r(3);
    const int vsteps = 200;
    const double t = bench::median_seconds(runs, [&] {
        for (int s = 0; s < vsteps; ++s) {
            for (auto& a : actions) a = policy(r);
            envs.step(actions);
        }
    });
    std::printf("VecEnv, %zu envs on %zu threads: %.0f env steps/s in all, %.0f per thread (wall)\n", n, pool.size(),
                double(n) * vsteps / t, double(n) * vsteps / t / double(pool.size()));
    return 0;
}
