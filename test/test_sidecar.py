"""Calibration sidecars (scene.json camera + odom.csv) make offline tracking use eqs. 1-3 and the safe distance."""
from __future__ import annotations

from pathlib import Path

import pytest

from stmot_ros.cli import main
from stmot_ros.core.config import preset
from stmot_ros.errors import DatasetError
from stmot_ros.mot15 import MOTSequence
from stmot_ros.runner import track_sequence
from stmot_ros.sidecar import load_sidecar


@pytest.fixture(scope="module")
def synth_seq(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("synth") / "s"
    assert main(["synth", "-o", str(out), "--preset", "clean", "--duration", "3", "--size", "320x180", "-q"]) == 0
    return out.parent / "s_mot"


def test_sidecar_is_loaded_and_interpolates(synth_seq: Path) -> None:
    side = load_sidecar(synth_seq, 20.0)
    assert side is not None and side.camera.width == 320
    assert side.pose(1) is not None and side.pose(10**6) is None


def test_safe_distance_applies_offline(synth_seq: Path) -> None:
    """With the sidecar a 10 m safe distance drops most tracks; without it (``calibrate=False``) the safe
    distance has no effect at all: the rows are those of any other safe distance, and more than at 10 m."""
    import numpy as np

    seq = MOTSequence.open(synth_seq)
    cfg = preset("default").replace(spatial=False)
    far = track_sequence(seq, cfg.replace(safe_distance=200.0))
    near = track_sequence(seq, cfg.replace(safe_distance=10.0))
    plain = track_sequence(seq, cfg.replace(safe_distance=10.0), calibrate=False)
    plain_far = track_sequence(seq, cfg.replace(safe_distance=200.0), calibrate=False)
    assert 0 < len(near.rows) < len(far.rows)
    assert np.array_equal(plain.rows, plain_far.rows)
    assert len(plain.rows) > len(near.rows)


def test_bad_odometry_names_file_and_line(tmp_path: Path) -> None:
    (tmp_path / "scene.json").write_text('{"camera": {"fx": 100, "fy": 100, "cx": 50, "cy": 40, "width": 100, '
                                         '"height": 80, "mount_height": 1.5, "pitch": 0.0}}')
    (tmp_path / "odom.csv").write_text("t,x,y,yaw\n0,0,0,0\n0.1,abc,0,0\n")
    with pytest.raises(DatasetError, match=r"odom\.csv:3"):
        load_sidecar(tmp_path, 10.0)
    assert load_sidecar(tmp_path / "missing", 10.0) is None


def test_safe_distance_removes_exactly_the_objects_beyond_it(tmp_path: Path) -> None:
    """Noise off: a detection is eliminated exactly when its object is beyond the safe distance. A pedestrian's
    distance is its footprint centre's (placed within 4 cm at 40-60 m: band 0.1 m, the 2-decimal rounding of
    det.txt); a car's is its footprint point nearest to the vehicle, where the box's foot row lies (eqs. 2-3 place
    it within 0.41 m at 40-60 m, the azimuth of the box centre not being that of the point: band 1 m)."""
    import json

    import numpy as np

    from stmot_ros.core.calibration import EgoPose, within_safe_distance, world_positions_and_distances
    from stmot_ros.core.detection import iou_matrix
    out = tmp_path / "s"
    assert main(["synth", "-o", str(out), "--preset", "clean", "--duration", "6", "--size", "640x360", "-q"]) == 0
    mot = tmp_path / "s_mot"
    scene = json.loads((mot / "scene.json").read_text())
    side = load_sidecar(mot, scene["fps"])
    assert side is not None
    det = np.loadtxt(mot / "det" / "det.txt", delimiter=",", ndmin=2)
    checked = {"pedestrian": 0, "car": 0}
    crossed = {"pedestrian": 0, "car": 0}
    for fr in scene["frames"]:
        d = det[det[:, 0] == fr["frame"]]
        if not len(d):
            continue
        ego = EgoPose(fr["t"], *fr["ego"])
        _, dist = world_positions_and_distances(d[:, 2:6], side.camera, ego)
        kept = within_safe_distance(dist, 50.0)
        boxes = np.array(fr["box"]).reshape(-1, 4)
        iou = iou_matrix(d[:, 2:6], boxes)
        for i in range(len(d)):
            j = int(np.argmax(iou[i]))
            car = fr["classes"][j] == "car"
            near = fr["near"][j]
            true = float(np.hypot(near[0] - fr["ego"][0], near[1] - fr["ego"][1])) if car else fr["distance"][j]
            bottom = boxes[j, 1] + boxes[j, 3]
            if iou[i, j] < 0.99 or abs(true - 50.0) < (1.0 if car else 0.1) or bottom > 359 \
                    or fr["box"][j] != fr["box_full"][j]:
                continue
            assert kept[i] == (true <= 50.0), (fr["frame"], fr["classes"][j], true, dist[i])
            checked[fr["classes"][j]] += 1
            crossed[fr["classes"][j]] += abs(true - 50.0) < 5.0
    print("checked", checked, "within 5 m of the circle", crossed)
    assert checked["pedestrian"] > 100 and checked["car"] > 20, checked
    assert crossed["pedestrian"] > 5 and crossed["car"] > 2, crossed  # decided close to the circle too


def test_a_receding_lead_car_ends_its_track_at_the_crossing(tmp_path: Path) -> None:
    """Generated scene, noise off: a lead car whose gap swings out to ~60 m. Its track ends when the car passes
    the 50 m circle; the recorded crossing time lies between the two frames around it, and the car's true
    distance (its near face, where the box's foot row is) crosses 50 m there. The crossing (eq. 1: time, odom
    point and box interpolated to the circle) is where the truth, interpolated the same way, crosses it."""
    import json

    import numpy as np

    from stmot_ros.core.calibration import EgoPose, crossing_fraction
    from stmot_ros.core.tracker import FrameInput, Tracker
    out = tmp_path / "s"
    assert main(["synth", "-o", str(out), "--preset", "clean", "--duration", "20", "--size", "640x360", "-q",
                 "--set", "lead_car=1.0", "--set", "lead_gap_offset=22", "--set", "lead_gap_swing=14"]) == 0
    mot = tmp_path / "s_mot"
    scene = json.loads((mot / "scene.json").read_text())
    seq = MOTSequence.open(mot)
    side = load_sidecar(mot, seq.info.frame_rate)
    assert side is not None
    tracker = Tracker(preset("vehicle").replace(spatial=False, safe_distance=50.0, size_priors=False))  # the foot
    exits, crossings = [], []
    for k in seq.frames():
        tracker.step(FrameInput(seq.detections[k], None, side.camera, side.pose(k)))
        exits += [(k, e) for e in tracker.exits]
    assert exits, "the lead car never left the safe-distance circle"
    dt = 1.0 / seq.info.frame_rate
    for k, e in exits:
        assert (k - 2) * dt < e.time <= (k - 1) * dt, (k, e.time)
        cur, prev = scene["frames"][k - 1], scene["frames"][k - 2]
        j = int(np.argmin([np.hypot(*(np.array(w) - e.world_xy)) for w in cur["world"]]))
        assert cur["classes"][j] == "car"
        oid = cur["ids"][j]

        def near_distance(fr: dict) -> float:
            i = fr["ids"].index(oid)
            return float(np.hypot(fr["near"][i][0] - fr["ego"][0], fr["near"][i][1] - fr["ego"][1]))
        assert near_distance(prev) <= 51.5 and near_distance(cur) >= 48.5, (near_distance(prev), near_distance(cur))
        # eq. 1 against the truth: the car's near face where its true distance crosses 50 m, and its true box
        i0, i1 = prev["ids"].index(oid), cur["ids"].index(oid)
        s_true = crossing_fraction(prev["near"][i0], cur["near"][i1], EgoPose(prev["t"], *prev["ego"][:3]),
                                   EgoPose(cur["t"], *cur["ego"][:3]), 50.0)
        t_true = prev["t"] + s_true * (cur["t"] - prev["t"])
        near_true = np.add(prev["near"][i0], s_true * np.subtract(cur["near"][i1], prev["near"][i0]))
        box_true = np.add(prev["box"][i0], s_true * np.subtract(cur["box"][i1], prev["box"][i0]))
        crossings.append((e.time - t_true, float(np.hypot(*(e.world_xy - near_true))),
                          float(np.abs(e.box - box_true).max()), e.box[3]))
    print("exits (time error s, point error m, box error px, box height px):", crossings)
    for dt_err, point_err, box_err, height in crossings:
        assert abs(dt_err) <= 1e-3 and point_err <= 0.02 and box_err <= 0.05  # measured: 0.08 ms, 1 mm, 0.003 px
