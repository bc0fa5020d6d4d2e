"""The simulated detector: exact with noise off; with noise on, misses grow with distance and occlusion,
scores follow visibility and size, boxes are noisy relative to their size, and false positives score low."""
from __future__ import annotations

import numpy as np

from stmot_ros.mot15 import read_mot_file

from test.synth.conftest import Run


def _pairs(run: Run) -> tuple[list[tuple[float, float, float, bool]], list[tuple[int, float, np.ndarray]]]:
    """Per candidate object (visibility, height px, distance, detected) and per detection (source, score, box)."""
    det = read_mot_file(run.result.mot_dir / "det" / "det.txt", "det")
    o = run.options
    objects, dets = [], []
    for f in run.scene["frames"]:
        rows = det[det[:, 0] == f["frame"]]
        assert len(rows) == len(f["det_sources"])
        for src, row in zip(f["det_sources"], rows):
            dets.append((src, float(row[6]), row[2:6]))
        found = set(f["det_sources"])
        for ident, box, vis, dist in zip(f["ids"], f["box"], f["visibility"], f["distance"]):
            if box is not None and vis > 0 and dist <= o.gt_max_distance:
                objects.append((vis, box[3], dist, ident in found, ident, f["frame"], box))
    return objects, dets


def test_clean_detector_is_exact(clean_run: Run) -> None:
    objects, dets = _pairs(clean_run)
    assert all(src != -1 for src, _, _ in dets)
    vis_min = clean_run.options.det_vis_min
    for vis, _, _, found, *_ in objects:
        assert found == (vis >= vis_min)
    by_key = {(o[5], o[4]): o[6] for o in objects}
    frames = [f["frame"] for f in clean_run.scene["frames"] for _ in f["det_sources"]]
    for (src, _, box), frame in zip(dets, frames):
        np.testing.assert_allclose(box, by_key[frame, src], atol=0.006)


def test_noisy_detector_errs_like_a_real_one(default_run: Run) -> None:
    objects, dets = _pairs(default_run)
    arr = np.array([o[:4] for o in objects], dtype=float)
    vis, height, dist, found = arr.T
    full = vis >= 0.8
    near, far = found[full & (dist < 30)].mean(), found[full & (dist > 60)].mean()
    clear, hidden = found[(vis >= 0.8) & (dist < 50)].mean(), found[(vis < 0.4) & (dist < 50)].mean()
    print(f"\nrecall: fully visible <30 m {near:.2f}, >60 m {far:.2f}; <50 m visible {clear:.2f}, "
          f"occluded (vis < 0.4) {hidden:.2f}")
    assert near > 0.85 and far < near - 0.2 and hidden < clear - 0.2
    scores = np.array([s for _, s, _ in dets])
    assert ((scores >= 0) & (scores <= 1)).all()
    fp = np.array([src == -1 for src, _, _ in dets])
    assert 0 < fp.sum() and np.median(scores[fp]) < np.median(scores[~fp]) - 0.2
    # scores of true detections rise with visibility and with size
    lookup = {(o[5], o[4]): o for o in objects}
    frames = [f["frame"] for f in default_run.scene["frames"] for _ in f["det_sources"]]
    tp = [(lookup[fr, src], s, box) for (src, s, box), fr in zip(dets, frames) if src != -1]
    tv = np.array([o[0] for o, _, _ in tp])
    th = np.array([o[1] for o, _, _ in tp])
    ts = np.array([s for _, s, _ in tp])
    assert np.corrcoef(tv, ts)[0, 1] > 0.2 and np.corrcoef(np.log(th), ts)[0, 1] > 0.2
    # box noise is relative to the size of the box
    rel = np.array([(box[2] - o[6][2]) / o[6][2] for o, _, box in tp if o[0] > 0.9 and o[6][3] > 30])
    assert 0.02 < np.std(rel) < 0.15
