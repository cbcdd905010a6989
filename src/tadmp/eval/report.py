"""The evaluation report: figures (PNG) and ``report.md``, written from the metrics record."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from tadmp._files import atomic_write
from tadmp.data.demonstration import Demonstration
from tadmp.eval.figures import _plt, _save, demonstration_figure, roc_figure
from tadmp.eval.markdown import table
from tadmp.eval.names import label
from tadmp.eval.trials import TrialSpec, load_arrays
from tadmp.model import TaskModel

__all__ = ["write_figures", "write_report"]


def _pct(x: float | None) -> str:
    return "-" if x is None or x != x else f"{100 * x:.1f} %"


def write_figures(
    out: Path,
    m: dict[str, Any],
    demo: Demonstration,
    model: TaskModel,
    specs: list[TrialSpec],
    trials: Path,
) -> dict[str, str]:
    """The report's figures into ``out`` from one demonstration's metrics ``m`` (the sections of
    :func:`tadmp.eval.experiments.evaluate`'s demonstration 0: no figure needs the others), its
    demonstration, model, trials and their folder; each figure's file name by its key."""
    plt = _plt()
    demonstration_figure(demo, out / "demonstration.png")
    figs: dict[str, str] = {"demonstration": "demonstration.png"}
    if "roc" in m["detection"]:
        roc_figure(m["detection"]["roc"], out / "roc.png")
        figs["roc"] = "roc.png"
    acc = m["classification"]["accuracy"]
    fig, ax = plt.subplots(figsize=(8, 3.5))
    names = list(acc)
    rows = m["classification"]["trials"]
    data = [[100 * r[n] for r in rows] for n in names]
    ax.boxplot(data, orientation="horizontal")
    ax.set_yticks(range(1, len(names) + 1), [label(n) for n in names], fontsize=8)
    ax.set_xlabel("per-trial stage accuracy [%]")
    ax.set_title("Stage classification across trials")
    figs["classification"] = "classification.png"
    _save(fig, out / figs["classification"])

    sweep = m["detection"]["n_sigma_sweep"]
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot(
        [s["n_sigma"] for s in sweep],
        [100 * s["false_alarm_rate"] for s in sweep],
        "o-",
        label="false alarms (nominal)",
    )
    ax.plot(
        [s["n_sigma"] for s in sweep],
        [100 * s["detection_rate"] for s in sweep],
        "s-",
        label="detections (jams)",
    )
    ax.set_xlabel("n_sigma")
    ax.set_ylabel("runs [%]")
    ax.legend(fontsize=8)
    ax.set_title("Threshold trade-off")
    figs["n_sigma"] = "n_sigma_sweep.png"
    _save(fig, out / figs["n_sigma"])

    jam = next((s for s in specs if s.name.startswith("norecovery_3mm")), None)
    if jam is not None:
        a = load_arrays(trials, jam)
        fig, ax = plt.subplots(figsize=(8, 3.2))
        t = a["t"] - a["t"][0]
        ax.semilogy(t, np.maximum(a["distance"], 1e-3), lw=0.8, label="d(F)")
        ax.semilogy(t, a["threshold"], color="C3", lw=1.2, label="mu_d + 6 sigma_d")
        ax.set_xlabel("time [s]")
        ax.legend(fontsize=8)
        ax.set_title("Mahalanobis distance, 3 mm misalignment (recovery off)")
        figs["distance"] = "distance_3mm.png"
        _save(fig, out / figs["distance"])

    rec = m["recovery"]
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for mode, shown in (
        ("paper", "paper spiral"),
        ("constant", "constant-speed spiral"),
        ("norecovery", "no recovery"),
        ("auto", "default rule (rotational search)"),
    ):
        rows = rec.get(mode, [])
        ax.plot(
            [r["offset_mm"] for r in rows],
            [100 * r["success_rate"] for r in rows],
            "o-",
            label=shown,
        )
    ax.axvline(3.0, color="grey", ls=":", label="paper: up to 3 mm")
    ax.set_xlabel("grasp offset [mm]")
    ax.set_ylabel("success [%]")
    ax.legend(fontsize=8)
    ax.set_title("Recovery")
    figs["recovery"] = "recovery.png"
    _save(fig, out / figs["recovery"])

    fig, ax = plt.subplots(figsize=(5, 5))
    for s in specs:
        if s.experiment == "goal":
            a = load_arrays(trials, s)
            ax.plot(
                1e3 * a["position"][:, 0],
                1e3 * a["position"][:, 1],
                lw=0.8,
                label=str(s.case.goal_mm),
            )
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=6)
    ax.set_title("Executions towards shifted goals (top view)")
    figs["goals"] = "goals.png"
    _save(fig, out / figs["goals"])
    return figs


def _auc(x: float | None) -> str:
    return "-" if x is None else f"{x:.3f}"


def _sec(x: float | None) -> str:
    return "-" if x is None else f"{x:.2f}"


def _roc_section(d: dict[str, Any], figs: dict[str, str]) -> list[str]:
    """Section 5's comparison against the baseline detectors: AUC, delays, false alarms."""
    if "roc" not in d:
        return []
    causes = sorted({c for r in d["roc"].values() for c in r["by_cause"]})
    auc, sec = _auc, _sec
    L = [
        "### Against baseline detectors (`detection.roc`, `detection.delay`, `detection.false_alarms`)",
        "",
        "ROC over each detector's threshold (nominal runs against failures), delays after the "
        "demonstrated insertion start at the detector's default threshold and at the lowest "
        "threshold with no false alarm on these nominal runs.",
        "",
        f"![roc]({figs['roc']})",
        "",
    ]
    header = ["detector", "AUC, all", *(f"AUC, {c}" for c in causes),
              "nominal runs flagged (default)", "alarms per nominal run", "detected (default)",
              "delay median / p90 [s]", "detected at zero false alarms",
              "its delay median [s]"]  # fmt: skip
    rows = []
    for name, r in d["roc"].items():
        dl, fa = d["delay"][name], d["false_alarms"][name]
        z = dl["zero_false_alarms"]
        rows.append([
            label(name), auc(r["auc"]), *(auc(r["by_cause"][c]["auc"]) for c in causes),
            f"{fa['runs_flagged']}/{fa['n_nominal']}", f"{fa['alarms_per_nominal_run']:.2f}",
            f"{dl['default']['detected']}/{dl['default']['of']}",
            f"{sec(dl['default']['median_s'])} / {sec(dl['default']['p90_s'])}",
            f"{z['detected']}/{z['of']}", sec(z["median_s"]),
        ])  # fmt: skip
    return [*L, *table(header, rows), ""]


FAILURE_NAMES = {
    "no_peg": "empty gripper",
    "dropped": "part dropped",
    "slip": "part slips in the gripper",
    "blocked": "hole blocked",
    "fixture_high": "fixture higher",
    "fixture_low": "fixture lower",
    "tilt": "grasp tilt",
    "light_contact": "on the rim, light press",
}


def _failures_section(f: dict[str, Any]) -> list[str]:
    """Section 9: the scene's failures, the executor's outcome and the detectors on them."""
    if not f:
        return []
    auc, sec = _auc, _sec
    L = [
        "## 9. Failures without excess force (`failures`)",
        "",
        "Failures of the set-up rather than of the grasp's position: an empty gripper, a part "
        "dropped during the approach, a part that slides up in the fingers under the press, "
        "debris in the hole, a fixture higher or lower than demonstrated, a tilted grasp, a part "
        "on the hole's rim under a controller that clips its force below the demonstration's "
        "largest. Each runs as the executor runs it by default (the contact, progress, payload "
        "and slip watches and recovery on), and again without recovery or watches, logged, for "
        "the detectors (the "
        "demonstration's largest force: "
        f"{f['demonstration_max_force_n']:.1f} N).",
        "",
    ]
    rows = []
    for name, c in f["classes"].items():
        w = c["without_watch"]
        rows.append([
            FAILURE_NAMES.get(name, name), str(c["runs"]), f"{c['flagged']}/{c['runs']}",
            f"{c['right_outcome']}/{c['runs']}", f"{c['search_started']}/{c['runs']}",
            f"{c['success']}/{c['runs']}", sec(c["detection_time_s_median"]),
            f"{c['max_force_n_max']:.1f}",
            f"{w['went_in']}/{w['runs']}", f"{w['done_short']}/{w['runs']}",
        ])  # fmt: skip
    L += table(["failure", "runs", "flagged", "named rightly", "search started", "success",
                "flagged at [s, median]", "max force [N]", "without the watch: went in",
                "ended done, short"], rows)  # fmt: skip
    outcomes = sorted({o for row in f["confusion"].values() for o in row})
    L += ["", f"Outcome by failure (`failures.confusion`); named rightly overall: "
          f"{_pct(f['diagnosis_accuracy'])} (CI {_pct(f['diagnosis_ci95'][0])}-"
          f"{_pct(f['diagnosis_ci95'][1])}).", ""]  # fmt: skip
    L += table(["failure", *outcomes], [
        [FAILURE_NAMES.get(n, n), *(str(row.get(o, 0)) for o in outcomes)]
        for n, row in f["confusion"].items()
    ])  # fmt: skip
    d = f["detectors"]
    causes = [c for c in f["classes"] if c in next(iter(d["roc"].values()))["by_cause"]]
    L += ["", "The detectors on the logged runs against the nominal runs: AUC, detected at the "
          "default threshold, the delay after the failure's onset and |F| at the flag (medians; "
          "`failures.detectors`).", ""]  # fmt: skip
    header = ["failure", "detector", "AUC", "detected", "delay [s]", "|F| at flag [N]",
              "nominal runs flagged"]  # fmt: skip
    rows = []
    for c in causes:
        for name, r in d["roc"].items():
            dl, fa = d["delay"][name]["by_cause"][c], d["false_alarms"][name]
            rows.append([FAILURE_NAMES.get(c, c), label(name), auc(r["by_cause"][c]["auc"]),
                         f"{dl['detected']}/{dl['of']}", sec(dl["median_s"]),
                         sec(dl["force_at_flag_n_median"]),
                         f"{fa['runs_flagged']}/{fa['n_nominal']}"])  # fmt: skip
    return [*L, *table(header, rows), ""]


def _rotational_section(rot: dict[str, Any]) -> list[str]:
    """Section 7: grasp yaw x lateral offset."""
    auto, nr, sp = rot.get("auto"), rot.get("norecovery"), rot.get("spiral")
    if auto is None:
        return []
    L = [
        "## 8. Grasp yaw and lateral offset (`rotational`)",
        "",
        "The peg held rotated about the insertion axis (a 33 mm square in a 35 mm square fits up to "
        "about 3.6 deg), alone and with a lateral offset in 4 directions. Default rule: the "
        "rotational search (centring from the contact torque, a yaw sweep of growing amplitude).",
        "",
    ]
    no = {row["yaw_deg"]: row for row in (nr or {}).get("by_yaw", [])}
    rows = []
    for row in auto["by_yaw"]:
        n = no.get(row["yaw_deg"])
        tm, tx = row["recovery_time_s_median"], row["recovery_time_s_max"]
        rows.append([
            f"{row['yaw_deg']:+.0f}", f"{_pct(row['success_rate'])} of {row['runs']}",
            _pct(n["success_rate"]) if n else "-", "-" if tm is None else f"{tm:.1f} / {tx:.1f}",
        ])  # fmt: skip
    L += table(["grasp yaw [deg]", "default rule", "no recovery",
                "recovery time median / max [s]"], rows)  # fmt: skip
    tm, tx = auto["recovery_time_s_median"], auto["recovery_time_s_max"]
    lo, hi = auto["success_ci95"]
    L += [
        "",
        f"All: {_pct(auto['success_rate'])} of {auto['runs']} (95 % CI {_pct(lo)}-{_pct(hi)}) with "
        f"recovery, {_pct(nr['success_rate']) if nr else '-'} without; recovery time median "
        + ("-" if tm is None else f"{tm:.1f} s, max {tx:.1f} s")
        + f"; failures flagged on {auto['nominal_flagged']} of {auto['n_nominal']} nominal runs "
        f"(no yaw, no offset), and on {auto['flagged_went_in']} of the {auto['n_went_in']} cases "
        "that went in without recovery (a yaw of 2 deg scrapes; the search then finds the hole "
        "at once).",
        "",
    ]
    if sp is not None:
        L += [
            "The paper's spiral on some of the cases (`rotational.spiral`): "
            + ", ".join(
                f"{row['yaw_deg']:+.0f} deg {_pct(row['success_rate'])} of {row['runs']}"
                for row in sp["by_yaw"]
            )
            + ".",
            "",
        ]
    if auto["failures"]:
        L += ["Runs that failed with the default rule:", ""]
        L += [f"- yaw {f['yaw_deg']:+.0f} deg, {f['offset_mm']:.0f} mm at {f['direction_deg']:.0f} "
              f"deg: {f['abort_reason'] or 'not inserted'} ({f['message']})"
              for f in auto["failures"]]  # fmt: skip
        L.append("")
    return L


def write_report(out: Path, m: dict[str, Any], figs: dict[str, str]) -> None:
    """``report.md`` into ``out`` from the metrics ``m``, showing the figures ``figs``
    (:func:`write_figures`, already in ``out``)."""
    L: list[str] = ["# tadmp evaluate", ""]
    demos = m.get("demonstrations", [])
    L += [
        f"{'Quick run' if m['quick'] else 'Full run'}: {m['n_trials']} simulated trials over "
        f"{max(len(demos), 1)} demonstration(s), {m['wall_time_s']:.0f} s. Sections 1-6 and 8 are "
        "demonstration 0's (the paper's protocol: one demonstration); section 0 gives every "
        "demonstration's. Every number below is in `metrics.json` under the key in brackets.",
        "",
    ]
    if demos:
        L += [
            "## 0. Across demonstrations (`demonstrations`, `across_demonstrations`)",
            "",
            "Each simulated demonstration (teleoperation seed) trains its own model, which runs "
            "every experiment.",
            "",
        ]
        rows = []
        for d in demos:
            h = d["metrics"]
            t3 = h["recovery_time_3mm_median_s"]
            rows.append([
                f"seed {d['seed']}",
                f"{_pct(h['stage_accuracy_mean'])}, {_pct(h['stage_accuracy_min'])}",
                _pct(h.get("stage_accuracy_paper_mean")), _pct(h["stage_accuracy_filter_mean"]),
                f"{h.get('false_alarms', '-')}/{h.get('n_nominal', '-')}",
                f"{h.get('jams_flagged', '-')}/{h.get('n_jams', '-')}",
                f"{h['all_succeed_up_to_mm']:.0f} mm", _pct(h["success_3mm"]),
                "-" if t3 is None else f"{t3:.1f} s",
            ])  # fmt: skip
        L += table(["demonstration", "stage accuracy (mean, min over trials)", "the paper's QDA",
                    "with the filter", "false alarms", "jams flagged", "all succeed up to",
                    "success at 3 mm", "recovery time at 3 mm (median)"], rows)  # fmt: skip
        a = m["across_demonstrations"]
        acc = a["stage_accuracy_mean"]
        L += [
            "",
            f"Over the {a['n_demonstrations']} demonstrations: stage accuracy {_pct(acc['mean'])} "
            f"mean (min {_pct(acc['min'])}, max {_pct(acc['max'])}, 95 % CI of the mean "
            f"{_pct(acc['ci95'][0])}-{_pct(acc['ci95'][1])}); lowest single trial "
            f"{_pct(a['stage_accuracy_min']['min'])}.",
        ]
        for key, what in (("false_alarms", "false alarms on nominal runs"),
                          ("jams_flagged", "jams flagged")):  # fmt: skip
            if key in a:
                k = a[key]
                L.append(f"{what[0].upper() + what[1:]}: {k['count']}/{k['of']} (95 % CI "
                         f"{_pct(k['ci95'][0])}-{_pct(k['ci95'][1])}).")  # fmt: skip
        L.append("")
    L += [
        "## 7. Summary against the paper (`summary`)",
        "",
    ]
    L += table(["quantity", "paper", "ours", "how measured"],
               [[r["quantity"], r["paper"], r["ours"], r["how"]] for r in m["summary"]])  # fmt: skip
    L += [
        "",
        "## 1. Demonstration (`demonstration`)",
        "",
        f"![demonstration]({figs['demonstration']})",
        "",
    ]
    L += [f"- {k}: {v[0]}-{v[1]} s" for k, v in m["demonstration"]["intervals_s"].items()]
    c = m["classification"]
    L += [
        "",
        "## 2. Stage classification across trials (`classification`)",
        "",
        f"![classification]({figs['classification']})",
        "",
    ]
    classifiers = list(c["accuracy"])  # one list: the summary's rows and the per-trial columns
    L += table(["classifier", "mean +- std", "95 % CI of the mean", "min"], [
        [label(name), f"{100 * s['mean']:.1f} +- {100 * s['std']:.1f} %",
         f"{100 * s['ci95'][0]:.1f}-{100 * s['ci95'][1]:.1f} %", f"{100 * s['min']:.1f} %"]
        for name, s in c["accuracy"].items()
    ])  # fmt: skip
    L += ["", "Per trial (`classification.trials`):", ""]
    L += table(["trial", "noise [N]", "friction", "grasp offset [mm]", *map(label, classifiers)], [
        [r["trial"], f"{r['noise_n']:.2f}", f"{r['friction']:.2f}", f"{r['offset_mm']:.2f}",
         *(_pct(r.get(n)) for n in classifiers)]
        for r in c["trials"]
    ])  # fmt: skip
    sc = c.get("stage_changes")
    if sc and sc["n"]:
        L += ["", f"Stage changes per nominal run (`classification.stage_changes`, "
              f"{sc['boundaries']} boundaries): the sensed stage (the log's, through the stage "
              f"sequencer) median {sc['online']['median']:.0f}, max {sc['online']['max']}; "
              f"{sc['runs_one_per_boundary']}/{sc['n']} runs change once per boundary. The "
              f"model's classifier per sample: median {sc['per_sample']['median']:.0f}, max "
              f"{sc['per_sample']['max']}."]  # fmt: skip
    iv = m["intervals"]
    L += [
        "",
        "## 3. Stage intervals (`intervals`, `classification.transition_error_s`)",
        "",
        f"Trial {iv['trial']}, accuracy {_pct(iv['accuracy'])}:",
        "",
    ]
    L += table(["stage", "true [s]", "predicted [s]"], [
        [k, f"{iv['true_s'][k][0]}-{iv['true_s'][k][1]}",
         "{}-{}".format(*iv["predicted_s"].get(k, ["-", "-"]))]
        for k in iv["true_s"]
    ])  # fmt: skip
    L += [
        "",
        "Transition-time errors over all trials (QDA): "
        + ", ".join(
            f"{k} median {v['median_abs']:.2f} s, max {v['max_abs']:.2f} s"
            for k, v in c["transition_error_s"].items()
        ),
        "",
    ]
    g = m["goals"]
    L += [
        "## 4. Goal generalisation without retraining (`goals`)",
        "",
        f"![goals]({figs['goals']})",
        "",
    ]
    L += table(["goal [mm]", "success", "stage accuracy"], [
        [tuple(r["goal_mm"]), "yes" if r["success"] else "no", _pct(r["stage_accuracy"])]
        for r in g["runs"]
    ])  # fmt: skip
    L += [
        "",
        f"Nominal-goal accuracy (mean of section 2): {_pct(g['nominal_accuracy_mean'])}; success rate "
        f"{_pct(g['success_rate'])}.",
        "",
    ]
    d = m["detection"]
    L += ["## 5. Failure detection (`detection`)", ""]
    if "distance" in figs:
        L += [f"![distance]({figs['distance']})", ""]
    L += [
        f"Offline on the logged force and predicted stage. Jams: no-recovery runs with offsets >= 1.5 mm "
        f"that did not go in; misaligned runs that went in anyway are counted apart (flagging them "
        f"starts a needless search); latency from the demonstrated insertion start "
        f"({d['jam_onset_s']:.1f} s), when the jam begins.",
        "",
    ]
    L += table(["detector", "false alarms (nominal)", "detection (jams)", "flagged, went in anyway",
                "latency median / max [s]"], [
        [label(name),
         f"{_pct(v['false_alarm_rate'])} (CI {_pct(v['false_alarm_ci95'][0])}-{_pct(v['false_alarm_ci95'][1])}, n={v['n_nominal']})",
         f"{_pct(v['detection_rate'])} (CI {_pct(v['detection_ci95'][0])}-{_pct(v['detection_ci95'][1])}, n={v['n_jams']})",
         f"{v.get('went_in_flagged', 0)}/{v.get('n_went_in', 0)}",
         f"{v['latency_s_median']:.2f} / {v['latency_s_max']:.2f}"]
        for name, v in d["variants"].items()
    ])  # fmt: skip
    for name, c in d.get("calibration", {}).items():
        L += ["", f"{label(name)} (`detection.calibration.{name}`): thresholds x {c['scale']:.3f}, "
              f"the split conformal quantile {c['quantile']:.3f} of {c['n']} simulated successful "
              f"runs' scores at alpha = {c['alpha']:g} (never below 1)."]  # fmt: skip
    L += ["", f"![n_sigma]({figs['n_sigma']})", ""]
    L += _roc_section(d, figs)
    r = m["recovery"]
    L += [
        "## 6. Recovery (`recovery`)",
        "",
        f"![recovery]({figs['recovery']})",
        "",
    ]
    by = {
        mode: {row["offset_mm"]: row for row in r.get(mode, [])}
        for mode in ("paper", "constant", "norecovery", "auto")
    }
    rows = []
    for off, row in by["paper"].items():
        cs, nr, au = by["constant"].get(off), by["norecovery"].get(off), by["auto"].get(off)
        rt = row["recovery_time_s_median"]
        at = None if au is None else au["recovery_time_s_median"]
        rows.append([
            f"{off:.0f}", f"{_pct(row['success_rate'])} of {row['runs']}",
            _pct(cs["success_rate"]) if cs else "-", _pct(nr["success_rate"]) if nr else "-",
            "-" if rt is None else f"{rt:.1f}",
            _pct(au["success_rate"]) + " of " + str(au["runs"]) if au else "-",
            "-" if at is None else f"{at:.1f}", f"{row['max_force_n_max']:.1f}",
        ])  # fmt: skip
    L += table(["offset [mm]", "paper spiral", "constant speed", "no recovery",
                "recovery time (paper, median) [s]", "default rule (rotational search)",
                "its recovery time (median) [s]", "max force [N]"], rows)  # fmt: skip
    first_fail = next((row for row in r["paper"] if row["success_rate"] < 1.0), None)
    why = ""
    if first_fail is not None:
        why = (
            f" It first fails at {first_fail['offset_mm']:.0f} mm ({_pct(first_fail['success_rate'])} of "
            f"{first_fail['runs']}; abort reasons: {', '.join(first_fail['abort_reasons']) or 'none'})."
        )
    L += [
        "",
        f"Every run succeeds up to {r['all_succeed_up_to_mm']:.0f} mm (`recovery.all_succeed_up_to_mm`); the "
        f"paper claims 3 mm.{why} Why: the spiral's radius grows as k t with k = 0.2 mm/s, so the time to reach "
        "an offset grows with it (median recovery time above), and the 8 mm bound on the radius, less the 1 mm "
        "clearance, ends the search (`radius_exhausted`) past about 7 mm, depending on where the demonstrated "
        "slide left the peg. Final depths and abort reasons per offset: `recovery.paper`.",
        "",
        "The default rule (`recovery.auto`) runs the rotational search when the sensor gives torque, as "
        "the simulated one does: it moves the peg against the centre of pressure of the contact, from the "
        "torque, instead of spiralling blind.",
        "",
    ]
    L += _rotational_section(m.get("rotational", {}))
    L += _failures_section(m.get("failures", {}))
    with atomic_write(out / "report.md", "w") as fh:
        fh.write("\n".join(L) + "\n")
