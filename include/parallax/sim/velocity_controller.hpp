// parallax/sim/velocity_controller.hpp: body-frame velocity + yaw-rate command -> thrust and body rates.
//
// The cascade of Decision 11, shaped like the rpg autopilot AvoidBench flies (SPEC §5.2): the
// command is turned to the world by the current heading and integrated into a position/heading
// reference (so hovering does not drift); a PD law on that reference gives the acceleration, its
// direction and the heading give the attitude, and an attitude P law gives the body rates that
// BodyRateController tracks. Stateful (the reference): reset() it when an episode starts.
//   parallax::sim::VelocityController vc; vc.reset(state);
//   parallax::sim::RateCommand r = vc.update(quad, state, {{1, 0, 0}, 0.0}, dt);
#pragma once

#include "parallax/sim/body_rate_controller.hpp"
#include "parallax/sim/multirotor.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace parallax::sim {

struct VelocityCommand {
    Eigen::Vector3d velocity = Eigen::Vector3d::Zero();  // m/s in the heading frame (x forward, y left, z up)
    double yaw_rate = 0.0;                               // rad/s about world z
};

struct VelocityControllerParams {
    double position_gain_xy = 1.0;        // 1/s^2, on the integrated reference
    double velocity_gain_xy = 3.0;        // 1/s (1 m/s step: 90% in 0.5 s, 10% overshoot)
    double position_gain_z = 2.0;
    double velocity_gain_z = 4.0;
    double max_position_error = 0.5;      // m: the reference is kept this close (no wind-up behind a wall)
    double max_horizontal_accel = 6.0;    // m/s^2 (~31 deg of tilt)
    double max_climb_accel = 6.0;         // m/s^2 above gravity
    double max_sink_accel = 6.0;          // m/s^2 below gravity (thrust stays >= g - this)
    double attitude_gain_xy = 8.0;        // 1/s, roll/pitch error -> rates
    double attitude_gain_yaw = 0.0;       // 1/s. 0: yaw rate is fed forward only; with the rate loop's
                                          // 0.2 s lag any heading feedback overshoots the commanded rate
    double max_yaw_error = 0.5;           // rad, as max_position_error for the heading

    template <class V>
    void fields(V& v)
    {
        v("position_gain_xy", position_gain_xy);
        v("velocity_gain_xy", velocity_gain_xy);
        v("position_gain_z", position_gain_z);
        v("velocity_gain_z", velocity_gain_z);
        v("max_position_error", max_position_error);
        v("max_horizontal_accel", max_horizontal_accel);
        v("max_climb_accel", max_climb_accel);
        v("max_sink_accel", max_sink_accel);
        v("attitude_gain_xy", attitude_gain_xy);
        v("attitude_gain_yaw", attitude_gain_yaw);
        v("max_yaw_error", max_yaw_error);
    }
};

class VelocityController {
public:
    explicit VelocityController(const VelocityControllerParams& params = {}) : p_(params) {}
    const VelocityControllerParams& params() const noexcept { return p_; }

    // Start holding where the drone is.
    void reset(const MultirotorState& s)
    {
        position_ref_ = s.position;
        yaw_ref_ = yaw_of(s.attitude);
    }
    const Eigen::Vector3d& position_reference() const noexcept { return position_ref_; }
    double yaw_reference() const noexcept { return yaw_ref_; }

    // One control period of length dt.
    RateCommand update(const Multirotor& quad, const MultirotorState& s, const VelocityCommand& cmd, double dt)
    {
        const double g = quad.params().gravity;
        const double yaw = yaw_of(s.attitude);
        const double cy = std::cos(yaw), sy = std::sin(yaw);
        const Eigen::Vector3d v_ref(cy * cmd.velocity.x() - sy * cmd.velocity.y(),
                                    sy * cmd.velocity.x() + cy * cmd.velocity.y(), cmd.velocity.z());

        position_ref_ += v_ref * dt;
        Eigen::Vector3d e_p = position_ref_ - s.position;
        if (e_p.norm() > p_.max_position_error) {
            e_p *= p_.max_position_error / e_p.norm();
            position_ref_ = s.position + e_p;
        }
        yaw_ref_ += cmd.yaw_rate * dt;
        double e_yaw = std::remainder(yaw_ref_ - yaw, 2.0 * std::numbers::pi);
        if (std::abs(e_yaw) > p_.max_yaw_error) {
            e_yaw = std::copysign(p_.max_yaw_error, e_yaw);
            yaw_ref_ = yaw + e_yaw;
        }

        const Eigen::Vector3d e_v = v_ref - s.velocity;
        Eigen::Vector3d a(p_.position_gain_xy * e_p.x() + p_.velocity_gain_xy * e_v.x(),
                          p_.position_gain_xy * e_p.y() + p_.velocity_gain_xy * e_v.y(),
                          p_.position_gain_z * e_p.z() + p_.velocity_gain_z * e_v.z());
        const double a_xy = std::hypot(a.x(), a.y());
        if (a_xy > p_.max_horizontal_accel) {
            a.x() *= p_.max_horizontal_accel / a_xy;
            a.y() *= p_.max_horizontal_accel / a_xy;
        }
        a.z() = std::clamp(a.z(), -std::min(p_.max_sink_accel, 0.9 * g), p_.max_climb_accel) + g;

        // Desired attitude: body z along a, body x as close to the reference heading as z allows.
        const Eigen::Vector3d z_b = a.normalized();
        const Eigen::Vector3d x_c(std::cos(yaw_ref_), std::sin(yaw_ref_), 0.0);
        const Eigen::Vector3d y_b = z_b.cross(x_c).normalized();
        const Eigen::Vector3d x_b = y_b.cross(z_b);
        Eigen::Matrix3d r_des;
        r_des << x_b, y_b, z_b;
        Eigen::Quaterniond q_e = s.attitude.conjugate() * Eigen::Quaterniond(r_des);
        if (q_e.w() < 0) q_e.coeffs() = -q_e.coeffs();

        RateCommand out;
        const Eigen::Matrix3d r = s.attitude.toRotationMatrix();
        out.collective_thrust = std::max(0.0, a.dot(r.col(2)));  // the part of a the current tilt can give
        const Eigen::Vector3d ff = r.transpose() * Eigen::Vector3d(0, 0, cmd.yaw_rate);
        out.body_rates = Eigen::Vector3d(2.0 * p_.attitude_gain_xy * q_e.x(), 2.0 * p_.attitude_gain_xy * q_e.y(),
                                         2.0 * p_.attitude_gain_yaw * q_e.z()) + ff;
        return out;
    }

private:
    VelocityControllerParams p_;
    Eigen::Vector3d position_ref_ = Eigen::Vector3d::Zero();  // world, m
    double yaw_ref_ = 0.0;                                    // rad
};

}  // namespace parallax::sim
