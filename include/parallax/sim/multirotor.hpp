// parallax/sim/multirotor.hpp: rigid-body quadrotor with first-order motors (Flightmare's model).
//
// State: world position/velocity (x forward, y left, z up), attitude q (world-from-body), body rates,
// 4 motor speeds. Per sub-step (SPEC §5.1, Decision 11): motors lag toward the wanted thrusts
// (omega <- c*omega + (1-c)*omega_des, c = exp(-dt/tau)), thrusts -> [T, tau] by the allocation
// matrix, then RK4 of p, q, v, w with thrust and torque held; q is renormalised every sub-step.
//   parallax::sim::Multirotor quad;                            // Flightmare defaults, 0.73 kg
//   auto s = quad.hover_state({0, 0, 3}); quad.step(s, Eigen::Vector4d::Constant(quad.hover_thrust()), 1.0);
#pragma once

#include "parallax/config.hpp"
#include "parallax/sim/integrators.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>

namespace parallax::sim {

// Plain values, loadable from JSON through fields(). Defaults: Flightmare flightlib's quadrotor
// (SPEC §5.1) with AvoidBench's motor time constant (Decision 11).
struct MultirotorParams {
    double mass = 0.73;                                       // kg
    double arm_length = 0.17;                                 // m, centre to motor
    std::array<double, 3> inertia = {0.73 / 12.0 * 0.17 * 0.17 * 4.5,   // kg m^2, diagonal
                                     0.73 / 12.0 * 0.17 * 0.17 * 4.5,   // (Flightmare: m/12 l^2 (4.5, 4.5, 7))
                                     0.73 / 12.0 * 0.17 * 0.17 * 7.0};
    double motor_speed_min = 150.0;                           // rad/s
    double motor_speed_max = 3000.0;                          // rad/s
    double motor_time_constant = 0.033;                       // s; <= 0 means instantaneous motors
    std::array<double, 3> thrust_map = {1.3298253500372892e-6, 0.0038360810526746033,
                                        -1.7689986848125325};  // T(w) = a w^2 + b w + c, N
    double yaw_moment_coefficient = 0.016;                    // kappa: yaw moment per newton of thrust
    std::array<double, 3> body_rate_limit = {6.0, 6.0, 6.0};  // rad/s, commands are clipped to it
    double gravity = 9.81;                                    // m/s^2, along -z
    double substep = 2.5e-3;                                  // s, the longest RK4 step

    template <class V>
    void fields(V& v)
    {
        v("mass", mass);
        v("arm_length", arm_length);
        v("inertia", inertia);
        v("motor_speed_min", motor_speed_min);
        v("motor_speed_max", motor_speed_max);
        v("motor_time_constant", motor_time_constant);
        v("thrust_map", thrust_map);
        v("yaw_moment_coefficient", yaw_moment_coefficient);
        v("body_rate_limit", body_rate_limit);
        v("gravity", gravity);
        v("substep", substep);
    }
};

struct MultirotorState {
    Eigen::Vector3d position = Eigen::Vector3d::Zero();       // world, m
    Eigen::Quaterniond attitude = Eigen::Quaterniond::Identity();  // world-from-body
    Eigen::Vector3d velocity = Eigen::Vector3d::Zero();       // world, m/s
    Eigen::Vector3d body_rates = Eigen::Vector3d::Zero();     // body, rad/s
    Eigen::Vector4d motor_speeds = Eigen::Vector4d::Zero();   // rad/s
    double time = 0.0;                                        // s
};

// Heading of a world-from-body attitude: the rotation about world z of the body x axis.
inline double yaw_of(const Eigen::Quaterniond& q)
{
    return std::atan2(2.0 * (q.w() * q.z() + q.x() * q.y()), 1.0 - 2.0 * (q.y() * q.y() + q.z() * q.z()));
}

class Multirotor {
public:
    using Vector13 = Eigen::Matrix<double, 13, 1>;  // (p, q.wxyz, v, w): what RK4 integrates

    explicit Multirotor(const MultirotorParams& params = {}) : p_(params)
    {
        PARALLAX_ASSERT(p_.mass > 0 && p_.arm_length > 0, "parallax::sim::Multirotor: mass and arm length must be > 0");
        PARALLAX_ASSERT(p_.inertia[0] > 0 && p_.inertia[1] > 0 && p_.inertia[2] > 0,
                        "parallax::sim::Multirotor: the inertia diagonal must be > 0");
        PARALLAX_ASSERT(p_.motor_speed_max > p_.motor_speed_min && p_.motor_speed_min >= 0,
                        "parallax::sim::Multirotor: motor speeds need 0 <= min < max");
        PARALLAX_ASSERT(p_.thrust_map[0] > 0, "parallax::sim::Multirotor: the thrust map needs a positive quadratic term");
        PARALLAX_ASSERT(p_.substep > 0, "parallax::sim::Multirotor: the sub-step must be > 0");
        inertia_ = {p_.inertia[0], p_.inertia[1], p_.inertia[2]};
        inertia_inv_ = inertia_.cwiseInverse();
        thrust_max_ = thrust_of(p_.motor_speed_max);
        PARALLAX_ASSERT(thrust_max_ > 0, "parallax::sim::Multirotor: the thrust map gives no thrust at the top motor speed");
        // Flightmare's motor layout t_BM = l/sqrt(2) [[1,-1,-1,1],[-1,-1,1,1]] (front-right, back-right,
        // back-left, front-left) with spins kappa (1,-1,1,-1). Torques are r x f, so roll is sum(y f)
        // and pitch -sum(x f). (Flightmare's matrix stacks rows x, y instead; its controller inverts the
        // same matrix, so only which motor does what differs, not the flight.)
        const double h = p_.arm_length * std::sqrt(0.5);
        const double k = p_.yaw_moment_coefficient;
        allocation_ << 1, 1, 1, 1,
                       -h, -h, h, h,
                       -h, h, h, -h,
                       k, -k, k, -k;
        allocation_inv_ = allocation_.inverse();
        lag_ = lag_for(p_.substep);
    }

    const MultirotorParams& params() const noexcept { return p_; }
    const Eigen::Vector3d& inertia() const noexcept { return inertia_; }        // diagonal, kg m^2
    const Eigen::Matrix4d& allocation() const noexcept { return allocation_; }  // [T, tau] = A f
    double thrust_max() const noexcept { return thrust_max_; }                  // per motor, N
    double hover_thrust() const noexcept { return p_.mass * p_.gravity / 4.0; } // per motor, N
    double collective_thrust_max() const noexcept { return 4.0 * thrust_max_ / p_.mass; }  // m/s^2

    double thrust_of(double w) const noexcept
    {
        return (p_.thrust_map[0] * w + p_.thrust_map[1]) * w + p_.thrust_map[2];
    }
    // The inverse of the thrust map (its larger root), unclamped.
    double speed_for(double thrust) const noexcept
    {
        const double a = p_.thrust_map[0], b = p_.thrust_map[1], c = p_.thrust_map[2];
        return (-b + std::sqrt(std::max(0.0, b * b - 4.0 * a * (c - thrust)))) / (2.0 * a);
    }

    // Motor thrusts for a wanted total thrust (N) and body torque (N m), clipped to what motors give.
    Eigen::Vector4d allocate(double thrust, const Eigen::Vector3d& torque) const noexcept
    {
        const Eigen::Vector4d f = allocation_inv_ * Eigen::Vector4d(thrust, torque.x(), torque.y(), torque.z());
        return f.cwiseMax(0.0).cwiseMin(thrust_max_);
    }

    // Hovering at `position` with heading `yaw`: motors already at the speed that holds the weight.
    MultirotorState hover_state(const Eigen::Vector3d& position, double yaw = 0.0) const
    {
        MultirotorState s;
        s.position = position;
        s.attitude = Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
        s.motor_speeds.setConstant(speed_for(hover_thrust()));
        return s;
    }

    // One sub-step of length dt (<= params().substep for the stated accuracy) toward the wanted
    // motor thrusts (N), held over the step as a flight controller's output is.
    void substep(MultirotorState& s, const Eigen::Vector4d& thrust_wanted, double dt) const
    {
        const double c = dt == p_.substep ? lag_ : lag_for(dt);
        Eigen::Vector4d speed_wanted;
        for (int i = 0; i < 4; ++i)
            speed_wanted[i] = std::clamp(speed_for(thrust_wanted[i]), p_.motor_speed_min, p_.motor_speed_max);
        s.motor_speeds = c * s.motor_speeds + (1.0 - c) * speed_wanted;
        Eigen::Vector4d f;
        for (int i = 0; i < 4; ++i) f[i] = std::clamp(thrust_of(s.motor_speeds[i]), 0.0, thrust_max_);
        const Eigen::Vector4d wrench = allocation_ * f;
        integrate(s, wrench[0] / p_.mass, wrench.tail<3>(), dt);
    }

    // Rigid body only: RK4 over dt with mass-normalised thrust (m/s^2) and body torque held.
    void integrate(MultirotorState& s, double thrust_per_mass, const Eigen::Vector3d& torque, double dt) const
    {
        Vector13 x;
        x << s.position, s.attitude.w(), s.attitude.x(), s.attitude.y(), s.attitude.z(), s.velocity, s.body_rates;
        x = rk4_step(x, dt, [&](const Vector13& y) { return derivative(y, thrust_per_mass, torque); });
        s.position = x.segment<3>(0);
        s.attitude = Eigen::Quaterniond(x[3], x[4], x[5], x[6]).normalized();
        s.velocity = x.segment<3>(7);
        s.body_rates = x.segment<3>(10);
        s.time += dt;
    }

    // Held motor thrusts over `duration`, cut into equal sub-steps no longer than params().substep.
    void step(MultirotorState& s, const Eigen::Vector4d& thrust_wanted, double duration) const
    {
        const int n = substeps_for(duration);
        const double dt = duration / n;
        for (int i = 0; i < n; ++i) substep(s, thrust_wanted, dt);
    }
    int substeps_for(double duration) const noexcept
    {
        return std::max(1, static_cast<int>(std::ceil(duration / p_.substep - 1e-9)));
    }

    // x' for x = (p, q, v, w): p' = v, q' = q (x) (0, w) / 2, v' = R(q) (0, 0, T/m) - g, w' = J^-1 (tau - w x J w).
    Vector13 derivative(const Vector13& x, double thrust_per_mass, const Eigen::Vector3d& torque) const noexcept
    {
        const double qw = x[3], qx = x[4], qy = x[5], qz = x[6];
        const Eigen::Vector3d w = x.segment<3>(10);
        Vector13 d;
        d.segment<3>(0) = x.segment<3>(7);
        d[3] = -0.5 * (qx * w.x() + qy * w.y() + qz * w.z());
        d[4] = 0.5 * (qw * w.x() + qy * w.z() - qz * w.y());
        d[5] = 0.5 * (qw * w.y() + qz * w.x() - qx * w.z());
        d[6] = 0.5 * (qw * w.z() + qx * w.y() - qy * w.x());
        // Third column of R(q): the body z axis (thrust direction) in the world.
        d[7] = thrust_per_mass * 2.0 * (qx * qz + qw * qy);
        d[8] = thrust_per_mass * 2.0 * (qy * qz - qw * qx);
        d[9] = thrust_per_mass * (qw * qw - qx * qx - qy * qy + qz * qz) - p_.gravity;
        d.segment<3>(10) = inertia_inv_.cwiseProduct(torque - w.cross(inertia_.cwiseProduct(w)));
        return d;
    }

private:
    double lag_for(double dt) const noexcept
    {
        return p_.motor_time_constant > 0 ? std::exp(-dt / p_.motor_time_constant) : 0.0;
    }

    MultirotorParams p_;
    Eigen::Vector3d inertia_, inertia_inv_;
    Eigen::Matrix4d allocation_, allocation_inv_;
    double thrust_max_ = 0.0;
    double lag_ = 0.0;  // exp(-substep / tau), the common case, computed once
};

}  // namespace parallax::sim
