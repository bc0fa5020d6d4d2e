"""Strict lockstep frames/s of two checkouts' nodes, replays alternated (benchmark, not a test).

    .venv/bin/python benchmarks/node_ab.py A_CHECKOUT B_CHECKOUT [--rounds 30] [--transport compressed|raw]

Node A runs the code of ``A_CHECKOUT`` (e.g. a ``git worktree`` of the commit before a change) and node B that of
``B_CHECKOUT``, each in its own process on its own claimed domain (LOCALHOST discovery), both started once; this
checkout's player replays the TUD-Stadtmitte bag through A and B in turn (``stmot replay --rate 0 --lockstep``,
strict), the order swapped every round so that a drift in machine speed hits both alike. Printed: each side's
median frames/s and the median and range of the per-round ratio B / A (each round's two replays are seconds
apart). Both nodes run the ``default`` preset, reliable QoS, calibration off, as in ``node_latency.py``.
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from benchmarks.node_latency import node_args  # noqa: E402
from stmot_ros.cli import default_mot15  # noqa: E402
from test.node.harness import node_process  # noqa: E402
from test.ros_env import claim_domain  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("a", type=Path, help="checkout of node A")
    ap.add_argument("b", type=Path, help="checkout of node B")
    ap.add_argument("--rounds", type=int, default=30)
    ap.add_argument("--transport", choices=("compressed", "raw"), default="compressed")
    ap.add_argument("--mot15", type=Path, default=None)
    args = ap.parse_args()
    for root in (args.a, args.b):
        if not (root / "stmot_ros" / "node" / "node.py").is_file():
            print(f"node_ab: error: {root} is not a stmot_ros checkout (no stmot_ros/node/node.py)", file=sys.stderr)
            return 2
    seq = (args.mot15 or default_mot15()) / "TUD-Stadtmitte"
    cli = [sys.executable, "-m", "stmot_ros.cli"]
    topic = "/camera/image_raw/compressed" if args.transport == "compressed" else "/camera/image_raw"
    ros_args = node_args(args.transport)  # the nodes of node_latency.py
    fps: dict[str, list[float]] = {"A": [], "B": []}
    with tempfile.TemporaryDirectory(prefix="stmot-node-ab-") as tmp:
        work = Path(tmp)
        subprocess.run([*cli, "convert", str(seq), "-o", str(work / "bag"), "-q",
                        *(["--raw"] if args.transport == "raw" else [])], check=True, cwd=REPO)
        bag = work / "bag" / seq.name
        with claim_domain() as ca, claim_domain() as cb:
            claims = {"A": ca, "B": cb}
            # PYTHONSAFEPATH: `python -m` would otherwise put the working directory (this checkout) first
            envs = {name: {**claims[name].env(), "PYTHONPATH": str(root.resolve()), "PYTHONSAFEPATH": "1"}
                    for name, root in (("A", args.a), ("B", args.b))}
            for name, env in envs.items():  # which code each node will run, said before any replay
                where = subprocess.run([sys.executable, "-c", "import stmot_ros; print(stmot_ros.__file__)"], env=env,
                                       cwd=REPO, capture_output=True, text=True, check=True).stdout.strip()
                print(f"node {name}: {Path(where).parent.parent}", flush=True)
            node = [sys.executable, "-m", "stmot_ros.node.node"]
            with node_process(ca, ros_args, work / "a.log", command=node, env=envs["A"]), \
                    node_process(cb, ros_args, work / "b.log", command=node, env=envs["B"]):
                for k in range(args.rounds):
                    for name in ("A", "B") if k % 2 == 0 else ("B", "A"):
                        summary = work / f"summary-{name}-{k}.json"
                        subprocess.run([*cli, "replay", str(bag), "--rate", "0", "--lockstep", "--lockstep-ahead", "0",
                                        "--topics", topic, "/detections", "--wait-for-subscribers", "1",
                                        "--wait-topics", topic, "/detections", "-q", "--summary-json", str(summary)],
                                       env=claims[name].env(), check=True, cwd=REPO, capture_output=True)
                        rep = json.loads(summary.read_text())
                        fps[name].append(rep["frames"] / rep["wall_s"])
    ratios = [b / a for a, b in zip(fps["A"], fps["B"])]
    print(f"{args.transport}: A {statistics.median(fps['A']):.1f} frames/s, B {statistics.median(fps['B']):.1f} "
          f"(medians of {args.rounds}); B / A per round: median {statistics.median(ratios):.3f}, "
          f"range {min(ratios):.2f}-{max(ratios):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
