// parallax/render/camera.hpp: a pinhole camera (intrinsics from field of view and resolution, pose).
//
// Optical frame as in OpenCV: x right, y down, z forward; `depth` is z, metres along the optical
// axis. Pixel (i, j) has its centre at (u, v) = (i, j), so a W-wide image has cx = (W - 1) / 2.
// f = (W/2) / tan(hfov/2) (SPEC Decision 12: 31.45 px at 64 px and 91 deg). The pose is
// world-from-camera: `rotation` holds the camera's right, down and forward axes as columns.
//   auto cam = parallax::render::Camera::from_hfov(64, 64, 91.f);
//   cam.look_at({-1.8f, 0.f, 3.f}, {10.f, 0.f, 3.f});
#pragma once

#include "parallax/config.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>
#include <numbers>
#include <optional>

namespace parallax::render {

struct Intrinsics {
    int width = 64, height = 64;  // pixels
    float fx = 0.f, fy = 0.f;     // focal lengths, pixels
    float cx = 0.f, cy = 0.f;     // principal point, pixels (pixel centres at integers)

    // Square pixels, principal point at the image centre.
    static Intrinsics from_hfov(int width, int height, float hfov_degrees)
    {
        PARALLAX_ASSERT(width > 0 && height > 0, "parallax::render::Intrinsics: width and height must be positive");
        PARALLAX_ASSERT(hfov_degrees > 0.f && hfov_degrees < 180.f, "parallax::render::Intrinsics: the field of view must lie in (0, 180) degrees");
        const float f = 0.5f * float(width) / std::tan(0.5f * hfov_degrees * std::numbers::pi_v<float> / 180.f);
        return {width, height, f, f, 0.5f * float(width - 1), 0.5f * float(height - 1)};
    }
    float hfov_degrees() const { return 2.f * std::atan(0.5f * float(width) / fx) * 180.f / std::numbers::pi_v<float>; }
};

struct Camera {
    Intrinsics intrinsics;
    Eigen::Matrix3f rotation = Eigen::Matrix3f::Identity();  // world from camera; columns: right, down, forward
    Eigen::Vector3f position = Eigen::Vector3f::Zero();      // optical centre, world frame
    float near = 0.05f;                                      // near clipping plane, metres

    static Camera from_hfov(int width, int height, float hfov_degrees)
    {
        Camera c;
        c.intrinsics = Intrinsics::from_hfov(width, height, hfov_degrees);
        return c;
    }

    Camera& set_pose(const Eigen::Matrix3f& world_from_camera, const Eigen::Vector3f& centre)
    {
        rotation = world_from_camera;
        position = centre;
        return *this;
    }
    // Looks from `eye` towards `target`, image "down" as close to -up as possible.
    Camera& look_at(const Eigen::Vector3f& eye, const Eigen::Vector3f& target,
                    const Eigen::Vector3f& up = Eigen::Vector3f::UnitZ())
    {
        const Eigen::Vector3f forward = (target - eye).normalized();
        Eigen::Vector3f right = forward.cross(up);
        PARALLAX_ASSERT(right.norm() > 1e-6f, "parallax::render::Camera::look_at: the view direction is parallel to up; pass another up");
        right.normalize();
        rotation.col(0) = right;
        rotation.col(1) = forward.cross(right);  // down
        rotation.col(2) = forward;
        position = eye;
        return *this;
    }

    Eigen::Vector3f to_camera(const Eigen::Vector3f& world) const { return rotation.transpose() * (world - position); }
    Eigen::Vector3f to_world(const Eigen::Vector3f& cam) const { return rotation * cam + position; }

    // (u, v, depth) of a world point in front of the near plane, pixel centres at integers.
    std::optional<Eigen::Vector3f> project(const Eigen::Vector3f& world) const
    {
        const Eigen::Vector3f p = to_camera(world);
        if (p.z() <= near) return std::nullopt;
        return Eigen::Vector3f(intrinsics.fx * p.x() / p.z() + intrinsics.cx, intrinsics.fy * p.y() / p.z() + intrinsics.cy, p.z());
    }
    // The viewing ray through (u, v) in the camera frame, scaled to depth 1 (z = 1).
    Eigen::Vector3f ray_camera(float u, float v) const
    {
        return {(u - intrinsics.cx) / intrinsics.fx, (v - intrinsics.cy) / intrinsics.fy, 1.f};
    }
    // The world point seen at (u, v) at the given depth.
    Eigen::Vector3f unproject(float u, float v, float depth) const { return to_world(depth * ray_camera(u, v)); }
};

}  // namespace parallax::render
