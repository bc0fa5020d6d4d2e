"""The ego pose: the 50 Hz /odom of the bag, interpolated with interpolate_pose at each image stamp, gives the true
ego pose: exactly (up to the chord of the curve between two samples) with noise off, across the yaw wrap-around,
and within the noise with it on."""
from __future__ import annotations

import math

import numpy as np

from msg_adapters.common import header_ns
from msg_adapters.geometry import odometry_pose
from stmot_ros.bags import BagReader, topics as T
from stmot_ros.core.calibration import EgoPose, PoseBuffer, interpolate_pose, wrap_angle

from test.synth.conftest import Run


def _odom(run: Run) -> tuple[list[EgoPose], list[int]]:
    with BagReader(run.result.bag) as r:
        odom = [(header_ns(m), *odometry_pose(m)) for _, m in r.messages(T.ODOM)]
        stamps = [header_ns(m) for _, m in r.messages(T.CAMERA_INFO)]
    return [EgoPose(ns / 1e9, x, y, yaw) for ns, x, y, yaw in odom], stamps


def _errors(run: Run) -> np.ndarray:
    poses, stamps = _odom(run)
    frames = run.scene["frames"]
    assert [f["stamp_ns"] for f in frames] == stamps
    out = []
    for f in frames:
        p = interpolate_pose(poses, f["stamp_ns"] / 1e9)
        x, y, yaw = f["ego"]
        out.append((f["t"], p.x - x, p.y - y, wrap_angle(p.yaw - yaw)))
    return np.array(out)


def test_exact_with_noise_off_and_across_the_wrap(clean_run: Run) -> None:
    err = _errors(clean_run)
    pos = np.hypot(err[:, 1], err[:, 2])
    print(f"\nclean odometry, interpolated at {len(err)} image stamps: max position error {pos.max() * 1e3:.3f} mm, "
          f"max yaw error {np.abs(err[:, 3]).max() * 1e6:.1f} urad")
    # linear interpolation over 20 ms of a curve: chord error v^2 k dt^2 / 8 < 0.3 mm
    assert pos.max() < 1e-3 and np.abs(err[:, 3]).max() < 2e-4
    # the true heading crosses +-pi during the run, between two odometry samples
    yaws = np.array([f["ego"][2] for f in clean_run.scene["frames"]])
    assert (np.abs(np.diff(yaws)) > math.pi).any()
    odom_yaw = np.array([p.yaw for p in _odom(clean_run)[0]])
    assert (np.abs(np.diff(odom_yaw)) > math.pi).any()


def test_written_odometry_equals_the_true_pose_when_clean(clean_run: Run) -> None:
    odom = clean_run.scene["odom"]
    np.testing.assert_array_equal(np.array(odom["true"]), np.array(odom["written"]))


def test_within_the_noise_with_noise_on(default_run: Run) -> None:
    o = default_run.options
    err = _errors(default_run)
    t = err[:, 0] + 0.5  # the drift starts at the first odometry sample, 0.5 s before frame 1
    sigma = np.sqrt(o.odom_pos_noise ** 2 + o.odom_pos_drift ** 2 * t)
    sigma_yaw = np.sqrt(o.odom_yaw_noise ** 2 + o.odom_yaw_drift ** 2 * t)
    assert (np.abs(err[:, 1:3]) <= 5 * sigma[:, None] + 1e-3).all()
    assert (np.abs(err[:, 3]) <= 5 * sigma_yaw + 2e-4).all()
    assert np.std(err[:, 1]) > 0.3 * o.odom_pos_noise  # there is noise
    print(f"\ndefault odometry: position error rms {np.sqrt((err[:, 1:3] ** 2).mean()) * 100:.1f} cm, "
          f"yaw error rms {np.degrees(np.sqrt((err[:, 3] ** 2).mean())):.3f} deg")


def test_a_node_reading_in_log_order_interpolates(clean_run: Run) -> None:
    """Detections are logged det_latency after their stamp: by then the odometry sample after the stamp has
    arrived, so a PoseBuffer fed in log-time order interpolates instead of extrapolating."""
    buf = PoseBuffer(maxlen=100)
    frames = {f["stamp_ns"]: f for f in clean_run.scene["frames"]}
    checked = 0
    with BagReader(clean_run.result.bag) as r:
        conns = [c for c in r.reader.connections if c.topic in (T.ODOM, T.DETECTIONS)]
        for conn, _, raw in r.reader.messages(connections=conns):
            msg = r.reader.deserialize(raw, conn.msgtype)
            if conn.topic == T.ODOM:
                buf.add(EgoPose(header_ns(msg) / 1e9, *odometry_pose(msg)))
                continue
            ns = header_ns(msg)
            p = buf.at(ns / 1e9)  # max_extrapolation 0: raises if it would have to extrapolate
            x, y, yaw = frames[ns]["ego"]
            assert math.hypot(p.x - x, p.y - y) < 1e-3 and abs(wrap_angle(p.yaw - yaw)) < 2e-4
            checked += 1
    assert checked == clean_run.options.frames
