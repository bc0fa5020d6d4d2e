"""Score named tracker settings on the KITTI tracking sequences in one process (detections read once).

    .venv/bin/python benchmarks/kitti_ablation.py [SETTINGS.jsonl] [--kitti DIR] [--sequences 0000 ...]
        [--preset vehicle] [--config config/kitti_pointrcnn.yaml] [--markdown OUT] [--json OUT]

SETTINGS.jsonl (default ``benchmarks/kitti_ablation.jsonl``) holds one JSON object a line, as
``benchmarks/ablation.jsonl`` does for MOT15: ``name`` names the row, ``preset`` replaces the base preset
(``--preset``, default ``vehicle``), ``calibrate: false`` tracks frames without camera and ego pose (no ground
positions, no safe distance, no ego-motion compensation: ``track_kitti_sequence(..., calibrate=False)``), and
every other key is a tracker setting applied on top of the base preset and ``--config`` (default
``config/kitti_pointrcnn.yaml``, the detector's score threshold; ``--config ''`` for none). Every line is
checked before the first sequence is tracked; a bad one stops the script with one line naming ``file:line``
and exit code 2.

Each setting tracks every sequence of ``--kitti`` (default ``$STMOT_KITTI``, else ``../shared/kitti``), and
TrackEval's Kitti2DBox scores car and pedestrian (:func:`stmot_ros.kitti.evaluate.evaluate_kitti`). Printed
and written (``--markdown``): one row per setting with car and pedestrian HOTA, MOTA and IDF1 combined and car
HOTA per sequence; then, when the settings hold the base with no overrides (full compensation),
``ego_motion_translation: false`` (heading only) and ``ego_motion_compensation: false`` (off) on the same
preset, a table per sequence of those three beside the distance driven and the total |yaw change|
(:class:`stmot_ros.kitti.geometry.KittiOdometry`), car HOTA, and pedestrian HOTA where the sequence has
pedestrians that count. ``--json`` writes every score.
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any, Callable  # noqa: E402

_REPO = Path(__file__).resolve().parents[1]
if str(_REPO) not in sys.path:  # run as a script: the repo root, for stmot_ros without an install
    sys.path.insert(0, str(_REPO))

from stmot_ros.core.config import PRESETS, TrackerConfig, load_config  # noqa: E402
from benchmarks.outputs import exit_code, write_outputs  # noqa: E402
from stmot_ros.errors import StmotError  # noqa: E402
from stmot_ros.kitti.dataset import KittiSequence, find_kitti_sequences  # noqa: E402
from stmot_ros.kitti.evaluate import KittiEvaluationReport, evaluate_kitti  # noqa: E402
from stmot_ros.kitti.geometry import odometry_from_poses  # noqa: E402
from stmot_ros.kitti.tracking import track_kitti_sequence  # noqa: E402

DEFAULT_SETTINGS = _REPO / "benchmarks" / "kitti_ablation.jsonl"
DEFAULT_CONFIG = _REPO / "config" / "kitti_pointrcnn.yaml"
CLASSES = ("car", "pedestrian")
METRICS = ("HOTA", "MOTA", "IDF1")
EGO_ROWS = (("off", {"ego_motion_compensation": False}), ("heading only", {"ego_motion_translation": False}),
            ("full", {}))
"""The ego-motion table's columns: label and the overrides that make the setting (on the same preset)."""


class AblationError(StmotError):
    """A settings file or one of its lines is malformed."""


@dataclass(frozen=True)
class Setting:
    """One line of a settings file: ``name``, base ``preset``, ``calibrate``, tracker ``overrides``, and the
    config they give (``cfg``); ``line`` is its 1-based line number."""

    name: str
    preset: str
    calibrate: bool
    overrides: dict[str, Any]
    cfg: TrackerConfig
    line: int


@dataclass
class Result:
    """Scores of one setting: ``report`` per class and sequence, ``seconds`` of tracking (all sequences)."""

    setting: Setting
    report: KittiEvaluationReport
    seconds: float
    boxes: int = 0
    combined: dict[str, dict[str, float | int]] = field(default_factory=dict)


@dataclass(frozen=True)
class Motion:
    """What the vehicle did over a sequence: ``distance_m`` driven and ``total_abs_yaw_deg`` turned (either
    way), from the poses; both NaN without poses."""

    distance_m: float
    total_abs_yaw_deg: float


def parse_settings(path: Path, base_preset: str = "vehicle", config: Path | None = DEFAULT_CONFIG) -> list[Setting]:
    """Every setting of the JSON-lines file ``path`` (blank lines skipped), each built and validated on
    ``base_preset`` + ``config``. AblationError naming ``path:line`` and the field when a line is wrong."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as e:
        raise AblationError(f"{path}: cannot read settings: {e.strerror or e}") from None
    load_config(config, base=base_preset)  # a bad config file is named on its own, not on a settings line
    settings: list[Setting] = []
    names: dict[str, int] = {}
    for lineno, raw in enumerate(text.split("\n"), start=1):
        if not raw.strip():
            continue
        where = f"{path}:{lineno}"
        try:
            obj = json.loads(raw)
        except json.JSONDecodeError as e:
            raise AblationError(f"{where}: not valid JSON: {e.msg} (column {e.colno})") from None
        if not isinstance(obj, dict):
            raise AblationError(f"{where}: expected a JSON object of settings, got {type(obj).__name__}")
        overrides = dict(obj)
        name = overrides.pop("name", None)
        preset_name = overrides.pop("preset", base_preset)
        calibrate = overrides.pop("calibrate", True)
        if name is None:
            name = json.dumps({k: v for k, v in obj.items()}) if obj else "base"
        if not isinstance(name, str) or not name.strip():
            raise AblationError(f"{where}: field 'name' must be a non-empty string, got {name!r}")
        if name in names:
            raise AblationError(f"{where}: field 'name' {name!r} is already used on line {names[name]}")
        if not isinstance(preset_name, str) or preset_name not in PRESETS:
            raise AblationError(f"{where}: field 'preset' {preset_name!r} is not one of {', '.join(PRESETS)}")
        if not isinstance(calibrate, bool):
            raise AblationError(f"{where}: field 'calibrate' must be true or false, got {calibrate!r}")
        try:
            cfg = load_config(config, base=preset_name).replace(**overrides)
        except StmotError as e:
            raise AblationError(f"{where}: {e}") from None
        names[name] = lineno
        settings.append(Setting(name, preset_name, calibrate, overrides, cfg, lineno))
    if not settings:
        raise AblationError(f"{path}: no settings (one JSON object a line)")
    return settings


def sequence_motion(seq: KittiSequence) -> Motion:
    """Distance driven (m) and total |yaw change| (deg) of ``seq`` from its poses."""
    if seq.poses is None:
        return Motion(math.nan, math.nan)
    odo = odometry_from_poses(seq.poses, seq.frame_rate)
    return Motion(odo.distance(), math.degrees(odo.total_abs_yaw_change()))


def run_setting(setting: Setting, seqs: list[KittiSequence]) -> Result:
    """Track every sequence with ``setting`` and score car and pedestrian."""
    t0 = time.perf_counter()
    tracks = {s.name: track_kitti_sequence(s, setting.cfg, calibrate=setting.calibrate) for s in seqs}
    seconds = time.perf_counter() - t0
    report = evaluate_kitti({s.name: (s.label_file, s.num_frames) for s in seqs}, tracks, CLASSES)
    return Result(setting, report, seconds, sum(len(t.frames) for t in tracks.values()),
                  {c: report.classes[c].combined for c in CLASSES})


def _f(x: float | int | None) -> str:
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.1f}"


def settings_table(results: list[Result], seqs: list[str]) -> str:
    """Markdown: a row per setting, car and pedestrian HOTA/MOTA/IDF1 combined, car IDS, car HOTA per sequence
    (– where a sequence has no car that counts)."""
    head = (["setting"] + [f"{c} {m}" for c in CLASSES for m in METRICS] + ["car IDS"]
            + [f"car HOTA {s}" for s in seqs])
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in results:
        car = r.report.classes["car"]
        cells = [r.setting.name] + [_f(r.combined[c][m]) for c in CLASSES for m in METRICS]
        cells.append(str(int(r.combined["car"]["IDS"])))
        cells += [_f(car.sequences[s]["HOTA"]) if car.gt_tracks.get(s) else "–" for s in seqs]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def ego_results(results: list[Result]) -> list[tuple[str, Result]] | None:
    """The off / heading only / full settings (:data:`EGO_ROWS`) on the first preset that has all three, or
    None."""
    for preset_name in dict.fromkeys(r.setting.preset for r in results):
        found = []
        for label, overrides in EGO_ROWS:
            match = next((r for r in results if r.setting.preset == preset_name and r.setting.calibrate
                          and r.setting.overrides == overrides), None)
            if match is None:
                break
            found.append((label, match))
        else:
            return found
    return None


def ego_table(ego: list[tuple[str, Result]], motion: dict[str, Motion]) -> str:
    """Markdown: per sequence, distance and total |yaw| beside car HOTA (and pedestrian HOTA where pedestrians
    count) of each ego-motion setting, and a combined row."""
    labels = [lab for lab, _ in ego]
    head = (["seq", "distance m", "total \\|yaw\\| deg"] + [f"car HOTA {lab}" for lab in labels]
            + [f"ped HOTA {lab}" for lab in labels])
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for s, m in motion.items():
        cells = [s, _f(m.distance_m), _f(m.total_abs_yaw_deg)]
        for cls in CLASSES:
            for _, r in ego:
                sc = r.report.classes[cls]
                cells.append(_f(sc.sequences[s]["HOTA"]) if sc.gt_tracks.get(s) else "–")
        lines.append("| " + " | ".join(cells) + " |")
    total = [sum(m.distance_m for m in motion.values()), sum(m.total_abs_yaw_deg for m in motion.values())]
    cells = ["combined", _f(total[0]), _f(total[1])]
    cells += [_f(r.combined[cls]["HOTA"]) for cls in CLASSES for _, r in ego]
    lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def markdown(results: list[Result], motion: dict[str, Motion]) -> str:
    """The settings table and, when the settings allow it, the ego-motion table below it."""
    out = settings_table(results, list(motion))
    ego = ego_results(results)
    if ego is not None:
        out += "\n" + ego_table(ego, motion)
    return out


def to_json(results: list[Result], motion: dict[str, Motion]) -> dict[str, Any]:
    """Every setting's scores (per class: per sequence and combined) and every sequence's motion."""
    def finite(x: Any) -> Any:
        if isinstance(x, dict):
            return {k: finite(v) for k, v in x.items()}
        return None if isinstance(x, float) and not math.isfinite(x) else x

    return finite({
        "sequences": {s: {"distance_m": m.distance_m, "total_abs_yaw_deg": m.total_abs_yaw_deg}
                      for s, m in motion.items()},
        "settings": [{"name": r.setting.name, "preset": r.setting.preset, "calibrate": r.setting.calibrate,
                      "overrides": r.setting.overrides, "seconds": round(r.seconds, 2), "boxes": r.boxes,
                      **r.report.to_json()} for r in results]})


def default_kitti() -> Path:
    """``STMOT_KITTI``, else ``../shared/kitti`` beside the checkout."""
    env = os.environ.get("STMOT_KITTI")
    return Path(env) if env else _REPO.parent / "shared" / "kitti"


def run(settings: list[Setting], seqs: list[KittiSequence], log: Callable[[str], None]) -> list[Result]:
    """Every setting over ``seqs``, one line of ``log`` each."""
    results = []
    for s in settings:
        r = run_setting(s, seqs)
        c, p = r.combined["car"], r.combined["pedestrian"]
        log(f"car HOTA {c['HOTA']:5.1f} MOTA {c['MOTA']:6.1f} IDF1 {c['IDF1']:5.1f} IDS {int(c['IDS']):4d} | "
            f"ped HOTA {p['HOTA']:5.1f} MOTA {p['MOTA']:7.1f} IDF1 {p['IDF1']:5.1f} | {r.seconds:5.1f} s | {s.name}")
        results.append(r)
    return results


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("settings", nargs="?", type=Path, default=DEFAULT_SETTINGS,
                    help="JSON-lines file of named settings (default benchmarks/kitti_ablation.jsonl)")
    ap.add_argument("--kitti", type=Path, default=None,
                    help="KITTI tracking folder (default: $STMOT_KITTI, else ../shared/kitti)")
    ap.add_argument("--sequences", nargs="+", default=None)
    ap.add_argument("--preset", default="vehicle", help="base preset of every setting (a line's 'preset' wins)")
    ap.add_argument("--config", default=str(DEFAULT_CONFIG),
                    help="YAML of tracker settings on the base preset (default config/kitti_pointrcnn.yaml; '' none)")
    ap.add_argument("--markdown", type=Path, help="write the tables as Markdown here")
    ap.add_argument("--json", type=Path, help="write every score as JSON here")
    args = ap.parse_args(argv)

    def body() -> int:
        if args.preset not in PRESETS:
            raise AblationError(f"--preset {args.preset!r}: not one of {', '.join(PRESETS)}")
        settings = parse_settings(args.settings, args.preset, Path(args.config) if args.config else None)
        for out in (args.markdown, args.json):  # before the run, not after minutes of tracking
            if out is not None and not out.resolve().parent.is_dir():
                raise AblationError(f"{out}: cannot write: folder {out.resolve().parent} not found")
        seqs = find_kitti_sequences(args.kitti or default_kitti(), args.sequences)
        for s in seqs:
            if s.detections is None or s.labels is None:
                raise AblationError(f"sequence {s.name} of {s.root}: needs det/ and label_02/ to be tracked and scored")
        motion = {s.name: sequence_motion(s) for s in seqs}
        results = run(settings, seqs, lambda msg: print(msg, flush=True))
        md = markdown(results, motion)
        print("\n" + md, end="")
        write_outputs(args.markdown, md, args.json, to_json(results, motion), allow_nan=False)
        return 0
    return exit_code("kitti_ablation", body)


if __name__ == "__main__":
    sys.exit(main())
