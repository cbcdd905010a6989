"""Real HIRO trials: a model from two successes of a batch against one from one, leave one out.

For each success of a batch, the model learns from the batch's other successes (the DMP from one
that shows every stage; the detector's statistics held out per demonstration,
``held_out_statistics="all"``, in-sample, ``"none"``, and tadmp's default, ``"sustained"``) and,
beside it, from that one alone; each classifies the held-out success
(stage accuracy, a false alarm?) and check the two failure trials (flagged?), with the detector's
force margin off (the distance alone) and on (tadmp's default). Batches whose trials skip a stage
(one sample of rotation) cannot give a reference and are reported as such.

Last, the issue's protocol as far as the data allows: a model from the three successes that show
every stage judges the other three successes and the failures (``three_successes``).

Run: python benchmarks/hiro_several.py [--data ../shared/data/hiro]
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples"))
from hiro_real_data import DEFAULT_DATA, trials  # noqa: E402

from tadmp import TaskModel  # noqa: E402
from tadmp.data.streams import tare_force  # noqa: E402
from tadmp.model.classify import classify_recording  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    args = ap.parse_args()
    all_trials = {k: tare_force(v, 0.5) for k, v in trials(args.data).items()}
    succ = sorted(k for k in all_trials if k.startswith("success"))
    fail = sorted(k for k in all_trials if k.startswith("failure"))
    batches: dict[str, list[str]] = {}
    for k in succ:  # a batch: trials of one day with the same stage structure
        full = bool(np.all(np.bincount(all_trials[k].labels, minlength=4) >= 2))
        batches.setdefault(f"{k.split('/')[1][:8]}, every stage: {full}", []).append(k)
    rows, skipped = [], []
    for margin in (None, 1.25):
        for members in batches.values():
            for held in members:
                train = [k for k in members if k != held]
                full = [k for k in train
                        if np.all(np.bincount(all_trials[k].labels, minlength=4) >= 2)]  # fmt: skip
                if not full:
                    skipped.append(held)
                    continue
                for kind, demos, held_out in (("several", train, "all"),
                                              ("several, in-sample statistics", train, "none"),
                                              ("several, tadmp's default", train, "sustained"),
                                              ("one", [full[0]], "none")):  # fmt: skip
                    model = TaskModel.learn([all_trials[k] for k in demos],
                                            reference=demos.index(full[0]), force_margin=margin,
                                            measured_positions=True,
                                            held_out_statistics=held_out)  # fmt: skip
                    test = all_trials[held]
                    res = classify_recording(model, test, goal=test.goal).summary()
                    flagged = [classify_recording(model, all_trials[f],
                                                  goal=all_trials[f].goal).summary()["failure_detected"]
                               for f in fail]  # fmt: skip
                    rows.append({"force_margin": margin, "model": kind, "trained_on": demos,
                                 "held_out": held, "accuracy": res["accuracy"],
                                 "false_alarm": res["failure_detected"],
                                 "failures_flagged": int(sum(flagged)), "failures": len(fail)})  # fmt: skip
    summary = {}
    for margin in (None, 1.25):
        for kind in ("several", "several, in-sample statistics", "several, tadmp's default",
                     "one"):
            sel = [r for r in rows if r["force_margin"] == margin and r["model"] == kind]
            if sel:
                summary[f"{kind}, force margin {margin}"] = {
                    "accuracy_min": min(r["accuracy"] for r in sel),
                    "accuracy_max": max(r["accuracy"] for r in sel),
                    "false_alarms": f"{sum(r['false_alarm'] for r in sel)}/{len(sel)}",
                    "failures_flagged": f"{sum(r['failures_flagged'] for r in sel)}/"
                    f"{sum(r['failures'] for r in sel)}",
                }
    # the protocol, as far as the data allows: a model from the three successes with every
    # stage (a batch holds three, so none of its own is left) judges the day's other three
    # successes (whose rotation lasts one sample) and the failures
    three = [k for k in succ if np.all(np.bincount(all_trials[k].labels, minlength=4) >= 2)]
    others = [k for k in succ if k not in three]
    protocol = {}
    for margin, held_out in ((None, "all"), (None, "none"), (1.25, "all"), (1.25, "sustained")):
        model = TaskModel.learn([all_trials[k] for k in three], force_margin=margin,
                                measured_positions=True, held_out_statistics=held_out)  # fmt: skip
        res = {k: classify_recording(model, all_trials[k], goal=all_trials[k].goal).summary()
               for k in [*others, *fail]}  # fmt: skip
        protocol[f"force margin {margin}, held-out statistics: {held_out}"] = {
            "trained_on": three,
            "false_alarms": f"{sum(res[k]['failure_detected'] for k in others)}/{len(others)}",
            "failures_flagged": f"{sum(res[k]['failure_detected'] for k in fail)}/{len(fail)}",
            "accuracy": {k: round(res[k]["accuracy"], 4) for k in others},
        }
    print(json.dumps({"summary": summary, "three_successes": protocol,
                      "no_reference": sorted(set(skipped)), "rows": rows}, indent=1))  # fmt: skip


if __name__ == "__main__":
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # HIRO's recordings carry no stiffness; it is position-controlled
        main()
