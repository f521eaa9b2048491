#!/usr/bin/python3
"""A tiny KITTI-raw-shaped fixture for tests/vision/kitti_raw_test.cpp (a few KB).

tests/data/kitti_tiny/2011_09_26/{calib_cam_to_cam.txt, calib_velo_to_cam.txt} with KITTI's own
2011_09_26 calibration numbers but S_rect_02 shrunk to 32x12 (so points land on a small image),
one drive with two frames: image_02/03 PNGs and Velodyne scans with points in front, behind, off the
image and sharing pixels. tests/data/kitti_tiny_depth.json holds the depth maps that Monodepth2's
generate_depth_map computes (re-implemented below with numpy, vel_depth=True, cam 2 and 3).
Run: /usr/bin/python3 scripts/make_kitti_fixture.py
"""
import json
import os
from collections import Counter

import numpy as np
from PIL import Image

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "data")
W, H = 32, 12

CAM = f"""calib_time: 09-Jan-2012 13:57:47
corner_dist: 9.950000e-02
S_rect_00: {W}.000000e+00 {H}.000000e+00
R_rect_00: 9.999239e-01 9.837760e-03 -7.445048e-03 -9.869795e-03 9.999421e-01 -4.278459e-03 7.402527e-03 4.351614e-03 9.999631e-01
P_rect_00: 7.215377e+00 0.000000e+00 1.609688e+01 0.000000e+00 0.000000e+00 7.215377e+00 5.7e+00 0.000000e+00 0.000000e+00 0.000000e+00 1.000000e+00 0.000000e+00
S_rect_01: {W}.000000e+00 {H}.000000e+00
R_rect_01: 1 0 0 0 1 0 0 0 1
P_rect_01: 7.215377e+00 0.000000e+00 1.609688e+01 -3.875744e+00 0.000000e+00 7.215377e+00 5.7e+00 0.000000e+00 0.000000e+00 0.000000e+00 1.000000e+00 0.000000e+00
S_rect_02: {W}.000000e+00 {H}.000000e+00
R_rect_02: 1 0 0 0 1 0 0 0 1
P_rect_02: 7.215377e+00 0.000000e+00 1.609688e+01 4.485728e-01 0.000000e+00 7.215377e+00 5.7e+00 2.163791e-03 0.000000e+00 0.000000e+00 1.000000e+00 2.745884e-03
S_rect_03: {W}.000000e+00 {H}.000000e+00
R_rect_03: 1 0 0 0 1 0 0 0 1
P_rect_03: 7.215377e+00 0.000000e+00 1.609688e+01 -3.395242e+00 0.000000e+00 7.215377e+00 5.7e+00 2.199936e-02 0.000000e+00 0.000000e+00 1.000000e+00 2.729905e-03
"""
VELO = """calib_time: 15-Mar-2012 11:37:16
R: 7.533745e-03 -9.999714e-01 -6.166020e-04 1.480249e-02 7.280733e-04 -9.998902e-01 9.998621e-01 7.523790e-03 1.480755e-02
T: -4.069766e-03 -7.631618e-02 -2.717806e-01
delta_f: 0.000000e+00 0.000000e+00
delta_c: 0.000000e+00 0.000000e+00
"""


def read_calib_file(path):
    float_chars = set("0123456789.e+- ")
    data = {}
    with open(path) as f:
        for line in f.readlines():
            key, value = line.split(":", 1)
            value = value.strip()
            data[key] = value
            if float_chars.issuperset(value):
                try:
                    data[key] = np.array(list(map(float, value.split(" "))))
                except ValueError:
                    pass
    return data


def generate_depth_map(calib_dir, velo_filename, cam=2, vel_depth=False):
    cam2cam = read_calib_file(os.path.join(calib_dir, "calib_cam_to_cam.txt"))
    velo2cam = read_calib_file(os.path.join(calib_dir, "calib_velo_to_cam.txt"))
    velo2cam = np.hstack((velo2cam["R"].reshape(3, 3), velo2cam["T"][..., np.newaxis]))
    velo2cam = np.vstack((velo2cam, np.array([0, 0, 0, 1.0])))
    im_shape = cam2cam["S_rect_02"][::-1].astype(np.int32)
    R_cam2rect = np.eye(4)
    R_cam2rect[:3, :3] = cam2cam["R_rect_00"].reshape(3, 3)
    P_rect = cam2cam["P_rect_0" + str(cam)].reshape(3, 4)
    P_velo2im = np.dot(np.dot(P_rect, R_cam2rect), velo2cam)
    velo = np.fromfile(velo_filename, dtype=np.float32).reshape(-1, 4)
    velo[:, 3] = 1.0
    velo = velo[velo[:, 0] >= 0, :]
    pts = np.dot(P_velo2im, velo.T).T
    pts[:, :2] = pts[:, :2] / pts[:, 2][..., np.newaxis]
    if vel_depth:
        pts[:, 2] = velo[:, 0]
    pts[:, 0] = np.round(pts[:, 0]) - 1
    pts[:, 1] = np.round(pts[:, 1]) - 1
    ok = (pts[:, 0] >= 0) & (pts[:, 1] >= 0) & (pts[:, 0] < im_shape[1]) & (pts[:, 1] < im_shape[0])
    pts = pts[ok, :]
    depth = np.zeros(im_shape[:2])
    depth[pts[:, 1].astype(int), pts[:, 0].astype(int)] = pts[:, 2]
    inds = pts[:, 1] * (im_shape[1] - 1) + pts[:, 0] - 1  # Monodepth2's sub2ind
    for dd in [item for item, count in Counter(inds).items() if count > 1]:
        same = np.where(inds == dd)[0]
        depth[int(pts[same[0], 1]), int(pts[same[0], 0])] = pts[same, 2].min()
    depth[depth < 0] = 0
    return depth


def main():
    rng = np.random.default_rng(7)
    date = os.path.join(ROOT, "kitti_tiny", "2011_09_26")
    drive = os.path.join(date, "2011_09_26_drive_0001_sync")
    os.makedirs(date, exist_ok=True)
    with open(os.path.join(date, "calib_cam_to_cam.txt"), "w") as f:
        f.write(CAM)
    with open(os.path.join(date, "calib_velo_to_cam.txt"), "w") as f:
        f.write(VELO)
    golden = {}
    for frame in (0, 5):
        name = "%010d" % frame
        for cam in ("image_02", "image_03"):
            d = os.path.join(drive, cam, "data")
            os.makedirs(d, exist_ok=True)
            Image.fromarray(rng.integers(0, 256, (H, W, 3), dtype=np.uint8)).save(os.path.join(d, name + ".png"))
        # Points ahead (x 2..60 m) spread over the view, some behind, some off the image, some twice.
        n = 150
        x = rng.uniform(2, 60, n)
        y = x * rng.uniform(-1.2, 1.2, n)
        z = x * rng.uniform(-0.5, 0.3, n) - 1.0
        pts = np.stack([x, y, z, rng.uniform(0, 1, n)], 1)
        pts[:10, 0] *= -1                              # behind the car
        pts = np.vstack([pts, pts[20:30] * [1.02, 1.02, 1.02, 1]])  # near-duplicates share pixels
        d = os.path.join(drive, "velodyne_points", "data")
        os.makedirs(d, exist_ok=True)
        velo_file = os.path.join(d, name + ".bin")
        pts.astype(np.float32).tofile(velo_file)
        for cam in (2, 3):
            depth = generate_depth_map(date, velo_file, cam, vel_depth=True)
            nz = np.argwhere(depth > 0)
            golden[f"{frame}_cam{cam}"] = [[int(v), int(u), float(depth[v, u])] for v, u in nz]
            print(f"frame {frame} cam {cam}: {len(nz)} pixels with depth")
    with open(os.path.join(ROOT, "kitti_tiny_depth.json"), "w") as f:
        json.dump({"generator": "scripts/make_kitti_fixture.py", "width": W, "height": H, "maps": golden}, f)


if __name__ == "__main__":
    main()
