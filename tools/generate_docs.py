"""Rewrite the generated parts of the documentation from the code's declarations.

Run: python tools/generate_docs.py [--check]

A generated part of a page sits between ``<!-- generated: NAME -->`` and ``<!-- end generated -->``;
NAME says what fills it (:data:`PARTS`). ``--check`` rewrites nothing and exits 1 when a page is out
of date (``tests/test_docs.py`` runs it so).
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
MARK = re.compile(r"(<!-- generated: (?P<name>[\w.-]+) -->\n)(?P<body>.*?)(<!-- end generated -->)",
                  re.S)  # fmt: skip


def _config(cls_name: str) -> Callable[[], str]:
    def table() -> str:
        import tadmp.config as config

        return config.markdown_table(config.settings(getattr(config, cls_name)))

    return table


def _ros2() -> str:
    from tadmp.ros2.parameters import markdown_table

    return markdown_table()


def _modes() -> str:
    from tadmp.core.modes import markdown_table

    return markdown_table()


RESULTS = ROOT / "docs" / "results"
"""The JSON the results come from: ``demo.json`` (``tadmp demo``'s ``summary.json``),
``evaluate.json`` (the full ``tadmp evaluate``'s ``metrics.json``), ``hiro_roc.json``
(``python benchmarks/detector_roc_hiro.py``), ``hiro_calibration.json`` (``python
benchmarks/hiro_calibration.py --out``), ``tilt_recovery.json`` (``python
benchmarks/tilt_recovery.py --json``)."""


def _json(name: str) -> dict[str, Any]:
    with open(RESULTS / name, encoding="utf-8") as fh:
        out: dict[str, Any] = json.load(fh)
    return out


def _demo_table() -> str:
    from tadmp.eval.markdown import table
    from tadmp.eval.showcase import SUMMARY_COLUMNS, summary_row

    runs = _json("demo.json")["runs"]
    return "\n".join(table(SUMMARY_COLUMNS, [summary_row(n, s) for n, s in runs.items()]))


_DETECTORS = (("tadmp", "tadmp (default)"), ("distance", "tadmp, no force margin"),
              ("paper", "the paper's rule"), ("force", "force threshold"),
              ("hmm", "HMM log-likelihood"))  # fmt: skip


def _mean(a: dict[str, Any], key: str, fmt: str) -> str:
    v = a.get(key)
    if not isinstance(v, dict) or v.get("mean") is None:
        return "-"
    return f"{v['mean']:{fmt}} ({v['min']:{fmt}}-{v['max']:{fmt}})"


def _headline() -> str:
    from tadmp.eval.markdown import table

    m = _json("evaluate.json")
    rows = [[r["quantity"], r["paper"], r["ours"]] for r in m["summary"]
            if "demonstrations" in r["quantity"]]  # fmt: skip
    a = m["across_demonstrations"]
    rows.append([
        "failure detection in simulation, ROC AUC: tadmp / a force threshold", "-",
        f"{_mean(a, 'auc_tadmp', '.3f')} / {_mean(a, 'auc_force', '.3f')}; median delay "
        f"{_mean(a, 'delay_median_s_tadmp', '.2f')} s / {_mean(a, 'delay_median_s_force', '.2f')}"
        " s: lateral offsets and grasp yaws push harder than any demonstration, so a threshold "
        "sees them too, and sooner",
    ])  # fmt: skip
    return "\n".join(table(["quantity", "paper", "tadmp"], rows))


def _evaluate_page() -> str:
    from tadmp.eval.markdown import table

    m = _json("evaluate.json")
    a = m["across_demonstrations"]
    n = a["n_demonstrations"]
    L = [f"From `tadmp evaluate --out DIR` ({m['n_trials']} simulated trials over {n} "
         f"demonstrations, each with its own model; `{'quick' if m['quick'] else 'full'}` run).",
         "", "### Against the paper", ""]  # fmt: skip
    L += table(["quantity", "paper", "tadmp", "how measured"],
               [[r["quantity"], r["paper"], r["ours"], r["how"]] for r in m["summary"]])  # fmt: skip
    L += ["", f"### Failure detectors on the same runs (mean over the {n} demonstrations, "
          "their range in brackets)", ""]  # fmt: skip
    L += table(["detector", "ROC AUC", "median delay [s]"], [
        [label, _mean(a, f"auc_{key}", ".3f"), _mean(a, f"delay_median_s_{key}", ".2f")]
        for key, label in _DETECTORS
    ])  # fmt: skip
    L += _calibrated_rows(a)
    L += ["", "The lateral offsets and grasp yaws push the force far above anything demonstrated: "
          "on them the stage-aware detector adds nothing over a plain force threshold, which "
          "flags sooner."]  # fmt: skip
    L += _failure_rows(m)
    return "\n".join(L)




def _failure_rows(m: dict[str, Any]) -> list[str]:
    """Section 9 of the evaluation (the scene's failures), when the run has it: demonstration
    0's runs per failure, and the totals over the demonstrations."""
    from tadmp.eval.markdown import table

    f = m.get("failures")
    a = m["across_demonstrations"]
    if not f or "failures_right" not in a:
        return []
    d = f["detectors"]

    def auc(det: str, c: str) -> str:
        v = d["roc"][det]["by_cause"].get(c, {}).get("auc")
        return "-" if v is None else f"{v:.3f}"

    def delay(det: str, c: str) -> str:
        r = d["delay"][det]["by_cause"].get(c)
        if r is None or r["median_s"] is None:
            return f"0/{r['of']}" if r else "-"
        return f"{r['detected']}/{r['of']}, {r['median_s']:.2f} s, {r['force_at_flag_n_median']:.1f} N"

    from tadmp.eval.report import FAILURE_NAMES

    rows = []
    for key, name in FAILURE_NAMES.items():
        c = f["classes"].get(key)
        if c is None:
            continue
        rows.append([name, f"{c['right_outcome']}/{c['runs']}", f"{c['search_started']}",
                     f"{c['without_watch']['done_short']}/{c['without_watch']['runs']}",
                     auc("tadmp_watch", key), auc("tadmp", key), auc("force", key),
                     delay("tadmp_watch", key), delay("force", key)])  # fmt: skip
    right, searched = a["failures_right"], a["failures_searched"]
    n = a["n_demonstrations"]
    return ["", "### Failures without excess force", "",
            f"The scene's failures (`tadmp evaluate` section 9): demonstration 0's runs, by "
            "default (named rightly: aborted with the failure's reason, or ended `done` with "
            "the part at its depth, after a search or the seat probe or neither, for a tilt, a "
            "slipping part and a part on the rim; contact searches started) and without "
            "recovery or the watches (ended `done` short of the depth, saying nothing; the "
            "detectors' AUC against the nominal runs, and detected / median delay / median |F| "
            "at the flag; \"with the watch\": the contact watch, its missing-contact rule on at "
            "2 s, which is off by default, and the progress, payload and slip watches). Over all "
            f"{n} demonstrations: {right['count']}/{right['of']} runs named rightly, "
            f"{searched['count']} searches started where none can help (an empty gripper, a "
            "dropped part, a "
            "displaced fixture, a blocked hole); AUC over every failure "
            f"{_mean(a, 'auc_failures_tadmp_watch', '.3f')} with the watches, "
            f"{_mean(a, 'auc_failures_tadmp', '.3f')} without them, "
            f"{_mean(a, 'auc_failures_force', '.3f')} for the force threshold.", "",
            *table(["failure", "named rightly", "searches", "without the watch: done, short",
                    "AUC, tadmp with the watch", "AUC, tadmp", "AUC, force threshold",
                    "tadmp with the watch: detected, delay, |F|", "force threshold: the same"],
                   rows)]  # fmt: skip


def _calibrated_rows(a: dict[str, Any]) -> list[str]:
    """The detectors calibrated on simulated successes beside the ones they scale (when the run
    has them)."""
    from tadmp.eval.markdown import table

    rows = []
    for key, label in (("", "tadmp default (force margin)"),
                       ("_tadmp_calibrated", "tadmp default, calibrated"),
                       ("_tolerant_10", "no force margin"),
                       ("_tolerant_10_calibrated", "no force margin, calibrated")):  # fmt: skip
        fa, jams = a.get(f"false_alarms{key}"), a.get(f"jams_flagged{key}")
        lat = a.get(f"latency_median_s{key or '_tadmp'}")
        if fa is None or jams is None:
            return []
        rows.append([label, f"{fa['count']}/{fa['of']}", f"{jams['count']}/{jams['of']}",
                     "-" if lat is None else f"{lat['mean']:.2f} ({lat['min']:.2f}-{lat['max']:.2f})"])  # fmt: skip
    return ["", "### Calibrated on simulated successes", "",
            "Each demonstration's thresholds scaled by the split conformal quantile of its "
            "calibration runs' scores (`detection.calibration`; never below 1), against the same "
            "nominal runs and jams, pooled over the demonstrations:", "",
            *table(["detector", "nominal runs flagged", "jams flagged",
                    "latency median [s], mean (range)"], rows)]  # fmt: skip


def _hiro_page() -> str:
    from statistics import median

    from tadmp.eval.markdown import table

    h = _json("hiro_roc.json")
    folds = len(h["trained_on"])
    L = [f"From `python benchmarks/detector_roc_hiro.py`: {h['n_successes']} real successes and "
         f"{h['n_failures']} failures of the HIRO snap assembly; leave one out over the "
         f"{folds} successes that show every stage (a model from one success judges the other "
         "successes and the failures). AUC per fold and of the pooled run scores; false alarms "
         "and failures flagged at each detector's default threshold, over all folds.", ""]  # fmt: skip

    def rows_of(summary: dict[str, Any]) -> list[list[str]]:
        rows = []
        for name, r in summary.items():
            auc = r["auc_per_fold"]
            delay = r.get("delay_default_s") or []
            rows.append([name, f"{min(auc):.3f}-{max(auc):.3f}", f"{r['auc_pooled']:.3f}",
                         r["false_alarms_default"], r["failures_flagged_default"],
                         f"{median(delay):.2f}" if delay else "-"])  # fmt: skip
        return rows

    header = ["detector", "AUC per fold", "AUC pooled", "false alarms (successes)",
              "failures flagged", "median delay [s]"]  # fmt: skip
    L += table(header, rows_of(h["summary"]))
    L += ["", "The failures were recorded in another year and at another speed than the "
          "successes, so a detector can separate them by timing alone. Without its force margin "
          "tadmp's distance threshold does not carry over from one success to the next."]  # fmt: skip
    if "phase_normalised" in h:
        L += ["", "Phase-normalised: every trial warped in time onto the fold's demonstration "
              "(piecewise-linear between the first contact and the start of mating, the approach "
              "onto the demonstration's approach), so that the two years' speeds decide nothing; "
              "delays are in the warped time.", ""]  # fmt: skip
        L += table(header, rows_of(h["phase_normalised"]))
        pn = h["phase_normalised"]
        ours, force = pn["tadmp default"]["auc_pooled"], pn["force threshold"]["auc_pooled"]
        if ours <= force:
            L += ["", f"Warped or not, the force threshold separates the failures as well as "
                  f"tadmp's default (pooled AUC {force:.3f} against {ours:.3f}): on these trials "
                  "the failures press harder than any success, and knowing the stage adds "
                  "nothing to that."]  # fmt: skip
        else:
            L += ["", f"Warped, tadmp's default separates the failures better than the force "
                  f"threshold (pooled AUC {ours:.3f} against {force:.3f})."]  # fmt: skip
    return "\n".join(L)


def _hiro_calibration_page() -> str:
    from tadmp.eval.markdown import table

    h = _json("hiro_calibration.json")
    n_cal = h["n_calibrate"]
    L = [f"From `python benchmarks/hiro_calibration.py`: per batch of the shared HIRO successes, a "
         f"model from {h['n_fit']} successes, calibrated on the next {n_cal['A']} (batch A) or "
         f"{n_cal['B']} (batch B) at alpha = {h['alpha']:g}, judges the batch's other successes "
         "(every alarm is false) and the 2 failures. The first split is each batch's own order "
         f"(independent test trials); {h['splits']} splits per batch pool judgements of "
         "repeated trials. Clopper-Pearson 95 % intervals.", ""]  # fmt: skip

    def pct(x: float) -> str:
        return f"{100 * x:.0f} %"

    rows = []
    for name, r in h["summary"].items():
        one, every = r["first split"], r["all splits"]
        rows.append([name, one["false_alarms"],
                     f"{every['false_alarms']} ({pct(every['false_alarm_ci95'][0])}-"
                     f"{pct(every['false_alarm_ci95'][1])})",
                     one["failures_flagged"], every["failures_flagged"]])  # fmt: skip
    L += table(["detector", "false alarms, first split", f"false alarms, {h['splits']} splits",
                "failures flagged, first split", f"failures flagged, {h['splits']} splits"],
               rows)  # fmt: skip
    return "\n".join(L)


def _calibration_sim_page() -> str:
    from tadmp.eval.markdown import table

    h = _json("calibration_sim.json")
    demos, n = h["demos"], h["n_per_demo"]

    def pct(lo_hi: list[float]) -> str:
        return f"{100 * lo_hi[0]:.1f}-{100 * lo_hi[1]:.1f} %"

    u, u0 = h["uncalibrated"], h["uncalibrated_without_margin"]
    L = [f"From `python benchmarks/calibration_sim.py`: {demos} demonstrations, {n} nominal "
         f"executions each without recovery (exchangeable: independent draws of grasp offset, "
         f"friction, sensor noise and seed) and {h['jams_per_demo']} jamming ones (grasp offsets "
         f"of 2-8 mm). Uncalibrated, tadmp's default detector flags {u['false_alarms']}/{u['n']} "
         f"nominal runs (Clopper-Pearson 95 % {pct(u['ci95'])}), and {u0['false_alarms']}/{u0['n']} "
         "without its force margin.", "",
         "**The stated rate.** Scales calibrated on `n` runs, each tested on as many other runs "
         "(disjoint blocks, so the pooled count is binomial), and the mean over 5000 random "
         "splits; split conformal promises at most `1/(n+1)` in expectation (the rank "
         "`ceil((n+1)(1-alpha))`), and the product's rule (never below 1) at most that:", ""]  # fmt: skip
    rows = []
    for c in h["alpha_checks"]:
        p = c["pooled"]
        for rule, label in (("bare", "conformal quantile"), ("floor_1", "never below 1 (tadmp)")):
            r = p[rule]
            rows.append([p["n_cal"], f"{p['alpha']:g}", label,
                         f"{r['false_alarms']}/{p['n_test']} ({pct(r['ci95'])})",
                         f"{100 * r['expected_rate_random_splits']:.1f} %"])  # fmt: skip
    L += table(["n", "alpha", "scale", "test runs flagged (95 %)", "random splits, mean"], rows)
    L += ["", "**What a zero rate costs.** Every threshold scaled by `c`: the nominal runs flagged "
          "(of each demonstration's) and the jams' median delay after the demonstrated "
          "insertion's start; the largest nominal score is the smallest scale with none:", ""]  # fmt: skip
    rows = []
    scales = [t["scale"] for t in h["per_demo"][0]["tradeoff"] if t["scale"] in (1.0, 2.0, 5.0, 10.0, 30.0)]
    for d in h["per_demo"]:
        top = max(d["scores"])
        pick = [t for t in d["tradeoff"] if t["scale"] in scales or abs(t["scale"] - top * 1.0001) < 1e-9]
        for t in pick:
            rows.append([d["seed"], f"{t['scale']:.3g}", f"{t['nominal_flagged']}/{d['n_nominal']}",
                         f"{t['flagged']}/{t['of']}", f"{t['median_delay_s']:.2f}"])  # fmt: skip
    L += table(["demonstration", "scale", "nominal runs flagged", "jams flagged",
                "median delay [s]"], rows)  # fmt: skip
    peaks = [r["peak_force_n"] for d in h["per_demo"] for r in d["over_1"]]
    over = [r["over_margin_s"] for d in h["per_demo"] for r in d["over_1"]]
    reach = [v for d in h["per_demo"] for v in d["jam_time_margin_to_peak_s"]]
    L += ["", f"**Why.** The nominal runs that score over 1 are successes whose peg stuck on the "
          f"hole's rim before it slid in: they pushed up to {max(peaks):.1f} N and stayed over the "
          f"force margin for up to {max(over):.2f} s, and then went in. A jam presses the same "
          f"way; from the margin it takes {min(reach):.2f}-{max(reach):.2f} s to reach the stuck "
          "successes' largest force. A detector of the force alone (a force threshold included) that "
          "raises no false alarm on those successes flags a jam that much later."]  # fmt: skip
    return "\n".join(L)


def _calibration_sim_headline() -> str:
    h = _json("calibration_sim.json")
    u = h["uncalibrated"]
    lo, hi = (100 * v for v in u["ci95"])
    return (f"The evaluation's nominal runs are 20 cases repeated in each demonstration. Over "
            f"{u['n']} independent nominal runs ({h['demos']} demonstrations, "
            f"`python benchmarks/calibration_sim.py`) tadmp's default detector flags "
            f"{u['false_alarms']} ({lo:.0f}-{hi:.0f} %): successes whose peg stuck on the rim "
            "before it slid in, which look like a jam for about a second; see the "
            "[limitations](docs/limitations.md).")  # fmt: skip


def _arm_grasp_page() -> str:
    from tadmp.eval.markdown import table

    h = _json("arm_grasp.json")
    L = ["From `python benchmarks/arm_grasp.py` (in the arm environment): the peg held at the "
         "start pose, pushed at its tip by each force for 0.3 s in turn; its tilt in the fingers "
         "and how far its centre moved in them (dropped: the fingers lost it, "
         "`ArmPegInHoleEnv.holding`: it turned over 30 deg or moved over 20 mm).",
         ""]  # fmt: skip
    rows = []
    for robot, rec in h["robots"].items():
        for case, pushes in rec["pushes"].items():
            cells = [f"{r['tilt_deg']:.2f} deg, {r['shift_mm']:.2f} mm"
                     + (" (dropped)" if r["dropped"] else "") for r in pushes]  # fmt: skip
            cells += ["-"] * (len(h["forces_n"]) - len(cells))
            rows.append([robot, case, *cells])
    L += table(["arm", "contact, push", *[f"{f:g} N" for f in h["forces_n"]]], rows)
    L += ["", "The stiffness at the TCP that the scene identifies (a +-3 N probe per axis), beside "
          "what robosuite's OSC gains predict (`kp` times the operational-space inertia at the "
          "grip site), beside what a press meets (the peg on the fixture's top face, its "
          "setpoint lowered in 1 mm steps: the slope of `F_z`), and the TCP's offset from its "
          "setpoint at rest in free space:", ""]  # fmt: skip
    rows = [[robot, ", ".join(f"{v:.0f}" for v in rec["identified_stiffness_n_per_m"]),
             ", ".join(f"{v:.0f}" for v in rec["osc_prediction_n_per_m"]),
             f"{rec['press']['contact_stiffness_z_n_per_m']:.0f}",
             ", ".join(f"{v:.2f}" for v in rec["press"]["free_offset_mm"])]
            for robot, rec in h["robots"].items()]  # fmt: skip
    L += table(["arm", "identified x, y, z [N/m]", "kp x inertia [N/m]", "pressed, z [N/m]",
                "setpoint - TCP at rest [mm]"], rows)  # fmt: skip
    return "\n".join(L)


def _tilt_recovery_page() -> str:
    from tadmp.eval.markdown import table

    h = _json("tilt_recovery.json")
    L = [f"From `python benchmarks/tilt_recovery.py --demos {h['demos']} --json "
         "docs/results/tilt_recovery.json`: per grasp tilt, the runs of the models of "
         f"{h['demos']} simulated demonstrations, {len(h['seeds'])} noise seeds each, under the "
         "default strategy rule, with the wedge rule (`wedge_ratio` 0.3: the tilt search) and "
         "without it (`wedge_ratio` none, the baseline); how many went in (the simulator's ground "
         "truth), how the others ended, how many ran the tilt search, its median time when it "
         "freed the part, and the largest |F|.", ""]  # fmt: skip
    rows = []
    for r in h["rows"]:
        others = ", ".join(f"{k} {v}" for k, v in sorted(r["others"].items())) or "-"
        med = "-" if r["tilt_search_median_s"] is None else f"{r['tilt_search_median_s']:.1f}"
        rows.append([r["tilt"], r["rule"], f"{r['went_in']}/{r['runs']}", others,
                     str(r["tilt_searches"]), med, f"{r['max_force_n']:.1f}"])  # fmt: skip
    L += table(["grasp tilt", "rule", "went in", "the others ended", "tilt searches",
                "median tilt search [s]", "largest |F| [N]"], rows)  # fmt: skip
    tot = h["total"]
    L += ["", "In all: " + "; ".join(f"{rule}: {v['went_in']}/{v['runs']} went in"
                                     for rule, v in tot.items()) + "."]  # fmt: skip
    return "\n".join(L)


ARM_EVAL = ("scene", "panda", "ur5e")
"""The robots of ``benchmarks/arm_eval.py``, each its own ``arm_eval_<robot>.json``."""


def _calibration_runs(h: dict[str, Any]) -> int:
    """The calibration runs an arm_eval JSON's wall time includes."""
    c = h.get("calibration")
    return 0 if not c else int(c["n"]) * len(c["models"])


def _arm_eval_page() -> str:
    from tadmp.eval.markdown import table

    names = [n for r in ARM_EVAL for n in (r, f"{r}_calibrated")]
    have = [r for r in names if (RESULTS / f"arm_eval_{r}.json").exists()]
    runs = {r.replace("_calibrated", ", calibrated"): _json(f"arm_eval_{r}.json") for r in have}
    L = ["From `python benchmarks/arm_eval.py --robot ROBOT --json "
         "docs/results/arm_eval_ROBOT.json` (the arms in the arm environment, tadmp's scene in the "
         "main one): per robot, one model per simulated demonstration, learnt from it and the "
         "next ones (`--per-model`, the column \"models\": models x demonstrations each), each "
         "running the same "
         "grid (nominal runs with small grasp offsets and friction and noise drawn over their "
         "ranges; a 3 mm grasp offset at 0, 90, 180 and 270 deg; a grasp yaw of +-6 deg), with "
         "the executor's default strategy rule. Clopper-Pearson 95 % intervals. For the offsets "
         "and yaws: how many runs went in, and of those flagged, how many a search recovered "
         "(a run may go in without touching the rim, and flag nothing). The peg's "
         "drift is the largest over the runs of how far it moved in the fingers by the end "
         "(along the gripper's axis, + out of the hand; across it; turned).", ""]  # fmt: skip
    rows = []
    for r, h in runs.items():
        n, o, y = h["nominal"], h["offset"], h["yaw"]

        def rate(k: int, m: int, ci: list[float]) -> str:
            return f"{k}/{m} ({100 * ci[0]:.0f}-{100 * ci[1]:.0f} %)"

        drifts = [x["grasp_drift"] for x in h["runs"] if x.get("grasp_drift")]
        drift = "-" if not drifts else (
            f"{max((d['axial_mm'] for d in drifts), key=abs):+.1f} / "
            f"{max(d['lateral_mm'] for d in drifts):.1f} mm, "
            f"{max((d['yaw_deg'] for d in drifts), key=abs):+.1f} deg")  # fmt: skip
        rows.append([r, f"{len(h['demos'])} x {h.get('per_model', 1)}",
                     rate(n["success"], n["n"], n["success_ci95"]),
                     f"{100 * n['stage_accuracy_mean']:.1f} % (lowest {100 * n['stage_accuracy_min']:.1f} %)",
                     rate(n["false_alarms"], n["n"], n["false_alarm_ci95"]),
                     f"{o['success']}/{o['n']} in; {o['recovered']}/{o['flagged']} recovered",
                     f"{y['success']}/{y['n']} in; {y['recovered']}/{y['flagged']} recovered",
                     " / ".join("-" if math.isnan(v) else f"{v:.1f}"
                                for v in (o["median_recovery_s"], y["median_recovery_s"])),
                     str(h["search_bound"]), drift,
                     f"{h['wall_s'] * h['jobs'] / (len(h['runs']) + _calibration_runs(h)):.0f}"])  # fmt: skip
    L += table(["robot", "models", "nominal success", "stage accuracy", "false alarms",
                "3 mm offset", "6 deg yaw", "median recovery [s], 3 mm / 6 deg",
                "left the search bound", "peg drift in the fingers", "wall per run [s]"],
               rows)  # fmt: skip
    cal = {r: h["calibration"] for r, h in runs.items() if h.get("calibration")}
    if cal:
        L += ["", "A robot's row \"calibrated\" (`--calibrate N --alpha A`): each model first ran N "
              "more nominal runs of its own (other seeds, recovery off), as a user records their "
              "successful runs, and every failure threshold was scaled by the split conformal "
              "quantile of their scores at A (never below 1); the grid then ran on the calibrated "
              "models, and the force threshold below beside them was calibrated on the same runs "
              "the same way. Per model: the uncalibrated detector's flags on those runs, how many "
              "went in without a search (a model none of whose runs did is left as it was: its "
              "flags are no false alarms), and the scales.", ""]  # fmt: skip
        crows = []
        for r, c in cal.items():
            for i, m in enumerate(c["models"]):
                ends = ", ".join(m.get("failed_ends", [])) or "-"
                crows.append([r, str(i), f"{c['n']}, alpha {c['alpha']:g}",
                              f"{m['false_alarms_uncalibrated']}/{m['runs']}",
                              f"{m['runs_succeeded']}/{m['runs']}", ends, f"{m['scale']:.2f}",
                              f"{m['force_threshold_scale']:.2f}"])  # fmt: skip
        L += table(["robot", "model", "calibration runs", "flagged before calibration",
                    "succeeded (used)", "the others ended", "tadmp's threshold scale",
                    "force threshold's scale"], crows)  # fmt: skip
    base = {r: h["force_threshold"] for r, h in runs.items() if "force_threshold" in h}
    if base:
        L += ["", "Beside the force threshold on the same runs (`ForceThreshold`: |F| over 1.25 "
              "times the demonstrations' largest on 10 consecutive samples, from each run's "
              "logged force): which flagged first. After tadmp's flag the run is the one tadmp's "
              "search made, so the threshold's flags count up to it; \"tadmp only\": the "
              "threshold had not flagged by then; \"threshold only\": tadmp never flagged. The "
              "last column: the median of the threshold's flag time minus tadmp's, where both "
              "flagged (negative: the threshold first).", ""]  # fmt: skip
        cols = ("tadmp", "threshold", "both", "tadmp only", "threshold only", "neither")
        brows = []
        for r, b in base.items():
            for name in ("nominal", "offset", "yaw"):
                e = b[name]
                lead = e["median_threshold_minus_tadmp_s"]
                brows.append([r, name, *(str(e[c]) for c in cols),
                              "-" if math.isnan(lead) else f"{lead:+.3f}"])  # fmt: skip
        L += table(["robot", "runs", "tadmp first", "threshold first", "same sample",
                    "tadmp only", "threshold only", "neither", "threshold - tadmp [s]"],
                   brows)  # fmt: skip
    return "\n".join(L)


PARTS: dict[str, Callable[[], str]] = {
    "arm-eval": _arm_eval_page,
    "arm-grasp": _arm_grasp_page,
    "calibration-sim-headline": _calibration_sim_headline,
    "results-calibration-sim": _calibration_sim_page,
    "results-hiro-calibration": _hiro_calibration_page,
    "demo-table": _demo_table,
    "headline": _headline,
    "results-evaluate": _evaluate_page,
    "results-hiro": _hiro_page,
    "ros2-parameters": _ros2,
    "learn-settings": _config("LearnConfig"),
    "executor-settings": _config("ExecutorConfig"),
    "sim-settings": _config("SimConfig"),
    "mode-table": _modes,
    "tilt-recovery": _tilt_recovery_page,
}


def render(text: str) -> str:
    """``text`` with every generated part filled anew (an unknown NAME is a ``KeyError``)."""

    def fill(m: re.Match[str]) -> str:
        return m.group(1) + PARTS[m.group("name")]().rstrip("\n") + "\n" + m.group(4)

    return MARK.sub(fill, text)


def stale(root: Path = ROOT) -> list[Path]:
    """The pages under ``root/docs`` (and the README) whose generated parts are out of date."""
    pages = [root / "README.md", *sorted((root / "docs").glob("*.md"))]
    return [p for p in pages if p.exists() and render(p.read_text()) != p.read_text()]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--check", action="store_true", help="report out-of-date pages, change none")
    args = ap.parse_args()
    old = stale()
    if args.check:
        for p in old:
            print(f"out of date: {p.relative_to(ROOT)} (run python tools/generate_docs.py)")
        return 1 if old else 0
    for p in old:
        p.write_text(render(p.read_text()))
        print(f"rewrote {p.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
