// bench/sim: quadrotor dynamics sub-steps per second (body-rate controller + motors + RK4), on one
// core and on every thread of the pool, against a straightforward Eigen transcription of
// Flightmare's Quadrotor::run (full 3x3 inertia and rotation matrices, exp() every sub-step) that
// is also the correctness reference. Target: >= 5 M sub-steps/s per core (RLtools' RK4 multirotor
// runs about 4.9 M/s on the reference machine). Usage: multirotor_bench [threads] [runs]
#include "bench.hpp"

#include "parallax/core/thread_pool.hpp"
#include "parallax/sim/flight_stack.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <vector>

using namespace parallax;
using namespace parallax::sim;

namespace {

// Flightmare's loop written the plain way: one sub-step of rate control, motors and RK4.
struct Reference {
    Eigen::Matrix3d J, J_inv;
    Eigen::Matrix4d B, B_inv;
    MultirotorParams p;
    explicit Reference(const Multirotor& q) : p(q.params())
    {
        J = q.inertia().asDiagonal();
        J_inv = J.inverse();
        B = q.allocation();
        B_inv = B.inverse();
    }
    double thrust(double w) const { return p.thrust_map[0] * w * w + p.thrust_map[1] * w + p.thrust_map[2]; }
    double speed(double t) const
    {
        const double a = p.thrust_map[0], b = p.thrust_map[1], c = p.thrust_map[2];
        return (-b + std::sqrt(b * b - 4 * a * (c - t))) / (2 * a);
    }
    void substep(MultirotorState& s, const RateCommand& cmd, double dt) const
    {
        const double tmax = thrust(p.motor_speed_max);
        const Eigen::Vector3d K(16.6, 16.6, 5.0);
        const Eigen::Vector3d tau_des = J * (K.asDiagonal() * (cmd.body_rates - s.body_rates)) + s.body_rates.cross(J * s.body_rates);
        Eigen::Vector4d f_des = B_inv * Eigen::Vector4d(p.mass * cmd.collective_thrust, tau_des.x(), tau_des.y(), tau_des.z());
        f_des = f_des.cwiseMax(0.0).cwiseMin(tmax);
        const double c = std::exp(-dt / p.motor_time_constant);
        Eigen::Vector4d f;
        for (int i = 0; i < 4; ++i) {
            const double w_des = std::clamp(speed(f_des[i]), p.motor_speed_min, p.motor_speed_max);
            s.motor_speeds[i] = c * s.motor_speeds[i] + (1 - c) * w_des;
            f[i] = std::clamp(thrust(s.motor_speeds[i]), 0.0, tmax);
        }
        const Eigen::Vector4d wrench = B * f;
        const Eigen::Vector3d tau = wrench.tail<3>();
        using X = Eigen::Matrix<double, 13, 1>;
        auto deriv = [&](const X& x) {
            X d;
            const Eigen::Quaterniond q(x[3], x[4], x[5], x[6]);
            const Eigen::Vector3d w = x.segment<3>(10);
            const Eigen::Quaterniond qd = q * Eigen::Quaterniond(0, w.x(), w.y(), w.z());
            d.segment<3>(0) = x.segment<3>(7);
            d.segment<4>(3) << 0.5 * qd.w(), 0.5 * qd.x(), 0.5 * qd.y(), 0.5 * qd.z();
            const Eigen::Matrix3d R = q.toRotationMatrix();
            d.segment<3>(7) = R * Eigen::Vector3d(0, 0, wrench[0] / p.mass) - Eigen::Vector3d(0, 0, p.gravity);
            d.segment<3>(10) = J_inv * (tau - w.cross(J * w));
            return d;
        };
        X x;
        x << s.position, s.attitude.w(), s.attitude.x(), s.attitude.y(), s.attitude.z(), s.velocity, s.body_rates;
        const X k1 = deriv(x), k2 = deriv(x + 0.5 * dt * k1), k3 = deriv(x + 0.5 * dt * k2), k4 = deriv(x + dt * k3);
        x += dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
        s.position = x.segment<3>(0);
        s.attitude = Eigen::Quaterniond(x[3], x[4], x[5], x[6]).normalized();
        s.velocity = x.segment<3>(7);
        s.body_rates = x.segment<3>(10);
        s.time += dt;
    }
};

// Commands that keep changing (so nothing is constant-folded), from a table (so the bench does not
// time sin() calls).
const std::vector<RateCommand>& command_table()
{
    static const std::vector<RateCommand> t = [] {
        std::vector<RateCommand> v(4096);
        for (long i = 0; i < 4096; ++i)
            v[i] = {9.81 + 0.5 * std::sin(1e-2 * i), {0.3 * std::sin(2e-2 * i), 0.2 * std::cos(3e-2 * i), 0.1}};
        return v;
    }();
    return t;
}
const RateCommand& command(long i) { return command_table()[static_cast<std::size_t>(i) & 4095]; }

// CPU time of this thread: on a shared machine it says what one core delivers, wall time does not.
double thread_seconds()
{
    timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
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

}  // namespace

int main(int argc, char** argv)
{
    bench::help(argc, argv, "multirotor_bench: quadrotor dynamics sub-steps per second, on one core and on the pool, against an Eigen transcription of Flightmare's Quadrotor::run.\nusage: multirotor_bench [threads] [runs]\n");
    const std::size_t threads = argc > 1 ? std::strtoul(argv[1], nullptr, 10) : default_thread_count();
    const int runs = argc > 2 ? std::atoi(argv[2]) : 7;
    bench::print_machine("sim dynamics: sub-steps per second (rate controller + motors + RK4, dt 2.5 ms, double)");

    FlightStack stack;
    const Multirotor& quad = stack.multirotor();
    const BodyRateController& rates = stack.body_rate_controller();
    const Reference ref(quad);
    const double dt = quad.params().substep;

    // Correctness first: 2 s of the same commands through both.
    {
        MultirotorState a = quad.hover_state({0, 0, 3}), b = a;
        for (long i = 0; i < 800; ++i) {
            quad.substep(a, rates.motor_thrusts(quad, a, command(i)), dt);
            ref.substep(b, command(i), dt);
        }
        const double err = (a.position - b.position).norm() + (a.attitude.coeffs() - b.attitude.coeffs()).norm();
        std::printf("# check: parallax vs reference after 800 sub-steps: |dp| + |dq| = %.2e %s\n", err, err < 1e-9 ? "OK" : "MISMATCH");
        if (!(err < 1e-9)) return 1;
    }

    const long n = 2'000'000;
    double sink = 0;
    auto ours = [&] {
        MultirotorState s = quad.hover_state({0, 0, 3});
        for (long i = 0; i < n; ++i) quad.substep(s, rates.motor_thrusts(quad, s, command(i)), dt);
        sink += s.position.z();
    };
    auto reference = [&] {
        MultirotorState s = quad.hover_state({0, 0, 3});
        for (long i = 0; i < n; ++i) ref.substep(s, command(i), dt);
        sink += s.position.z();
    };
    VelocityController vc;
    auto cascade = [&] {
        MultirotorState s = quad.hover_state({0, 0, 3});
        vc.reset(s);
        for (long i = 0; i < n; ++i) {
            const RateCommand& c = command(i);
            const RateCommand r = vc.update(quad, s, {{c.body_rates.x(), c.body_rates.y(), 0.0}, 0.2}, dt);
            quad.substep(s, rates.motor_thrusts(quad, s, r), dt);
        }
        sink += s.position.z();
    };
    struct Timed { double wall, cpu; };
    auto time = [&](auto& f) { return Timed{bench::median_seconds(runs, f), median_cpu_seconds(runs, f)}; };
    const Timed t_ref = time(reference), t_ours = time(ours), t_cascade = time(cascade);
    std::printf("%-44s %14s %14s\n", "1 thread, M sub-steps/s", "per wall s", "per CPU s");
    std::printf("%-44s %14.2f %14.2f\n", "reference (plain Eigen, Flightmare's loop)", n / t_ref.wall * 1e-6, n / t_ref.cpu * 1e-6);
    std::printf("%-44s %14.2f %14.2f   (x%.2f vs reference; target >= 5 per core)\n", "parallax Multirotor + BodyRateController",
                n / t_ours.wall * 1e-6, n / t_ours.cpu * 1e-6, t_ref.cpu / t_ours.cpu);
    std::printf("%-44s %14.2f %14.2f\n", "  + VelocityController every sub-step", n / t_cascade.wall * 1e-6, n / t_cascade.cpu * 1e-6);

    // Throughput on the pool: one drone per chunk, as VecEnv runs them.
    ThreadPool pool(threads);
    const std::size_t drones = pool.size() * 4;
    const long per = n / 4;
    const double t_pool = bench::median_seconds(runs, [&] {
        std::vector<double> z(drones);
        pool.parallel_for(drones, [&](std::size_t d0, std::size_t d1) {
            for (std::size_t d = d0; d < d1; ++d) {
                MultirotorState s = quad.hover_state({0, 0, 3});
                for (long i = 0; i < per; ++i) quad.substep(s, rates.motor_thrusts(quad, s, command(i + long(d))), dt);
                z[d] = s.position.z();
            }
        });
        for (double v : z) sink += v;
    });
    std::printf("%zu threads, %zu drones: %.2f M sub-steps/s in all, %.2f M per thread\n", pool.size(), drones,
                double(drones) * per / t_pool * 1e-6, double(drones) * per / t_pool * 1e-6 / double(pool.size()));
    std::printf("# (sink %.3g)\n", sink);
    return 0;
}
