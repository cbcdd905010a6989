"""The evaluation's summary against the paper (``metrics.json``: ``summary``)."""

# mypy: disable-error-code="no-untyped-def"

from __future__ import annotations

from typing import Any

from tadmp.eval.baselines import PHASED
from tadmp.eval.names import TADMP_DETECTOR, WATCH_DETECTOR

__all__ = ["paper_summary"]


def paper_summary(m: dict[str, Any]) -> list[dict[str, Any]]:
    """The ``summary`` rows of ``metrics.json`` (``quantity``, ``paper``, ``ours``, ``how``):
    the paper's numbers beside demonstration 0's, then the headline across demonstrations."""
    acc = m["classification"]["accuracy"]
    q = acc["qda_paper"]
    f = acc["qda_filter"]
    ph = acc[PHASED]
    rec = m["recovery"]
    three = next((r for r in rec["paper"] if r["offset_mm"] == 3.0), None)
    ours_iv = m["intervals"]["predicted_s"]
    across = m.get("across_demonstrations")
    rows = []
    if across is not None:
        n = across["n_demonstrations"]
        a, fa, jam = (
            across["stage_accuracy_mean"],
            across.get("false_alarms"),
            across.get("jams_flagged"),
        )
        s3 = across["success_3mm"]
        rows = [
            {"quantity": f"stage accuracy across {n} demonstrations", "paper": "one demonstration",
             "ours": f"{100 * a['mean']:.1f} % mean (min {100 * a['min']:.1f} %, 95 % CI "
                     f"{100 * a['ci95'][0]:.1f}-{100 * a['ci95'][1]:.1f} %); lowest trial "
                     f"{100 * across['stage_accuracy_min']['min']:.1f} %; the paper's QDA "
                     f"{100 * across['stage_accuracy_paper_mean']['mean']:.1f} % mean (min "
                     f"{100 * across['stage_accuracy_paper_mean']['min']:.1f} %)",
             "how": "each demonstration's model (its classifier: a Gaussian per third of each "
                    "stage) on its nominal trials (mean over trials, then over demonstrations)"},
            {"quantity": f"false alarms / jams flagged, {n} demonstrations", "paper": "-",
             "ours": "n/a" if fa is None or jam is None else
                     f"{fa['count']}/{fa['of']} nominal runs; {jam['count']}/{jam['of']} jams",
             "how": "tadmp's default detector, offline on the logged runs"},
            {"quantity": f"recovery at 3 mm, {n} demonstrations", "paper": "up to 3 mm",
             "ours": f"{100 * s3['mean']:.0f} % mean (min {100 * s3['min']:.0f} %); every run up "
                     f"to {across['all_succeed_up_to_mm']['min']:.0f} mm in every demonstration",
             "how": "the paper spiral, 8 directions (2 with --quick) per offset"},
        ]  # fmt: skip
        rot, rt = across.get("rotational_success"), across.get("rotational_recovery_time_median_s")
        if rot is not None and rt is not None:
            rows.append({
                "quantity": f"grasp yaw and offset, {n} demonstrations", "paper": "-",
                "ours": f"{100 * rot['mean']:.1f} % mean success (min {100 * rot['min']:.1f} %), "
                        f"median recovery {rt['mean']:.1f} s (max over demonstrations "
                        f"{across['rotational_recovery_time_max_s']['max']:.1f} s)",
                "how": "the default rule (rotational search from the torque), the yaw x offset "
                       "grid of section 8",
            })  # fmt: skip
        once = across.get("stage_changes_one_per_boundary")
        if once is not None:
            ps = across["stage_changes_per_sample_median"]
            rows.append({
                "quantity": f"stage changes per nominal run, {n} demonstrations", "paper": "-",
                "ours": f"{once['count']}/{once['of']} runs change the sensed stage once per "
                        f"boundary; the classifier per sample changes a median "
                        f"{ps['mean']:.0f} times per run (mean over demonstrations)",
                "how": "the log's stage (stage sequencer: stage_dwell_s, stage_back_dwell_s) "
                       "and the model's classifier per sample, on the nominal trials",
            })  # fmt: skip
        right, searched = across.get("failures_right"), across.get("failures_searched")
        if right is not None and searched is not None:
            aucs = {
                k: across[f"auc_failures_{k}"] for k in ("force", TADMP_DETECTOR, WATCH_DETECTOR)
            }
            rows.append({
                "quantity": f"failures without excess force, {n} demonstrations", "paper": "-",
                "ours": f"{right['count']}/{right['of']} runs named rightly, "
                        f"{searched['count']} contact searches started where none can help; "
                        f"AUC (mean) {aucs[WATCH_DETECTOR]['mean']:.3f} with the contact, "
                        "progress, payload and slip watches (the missing-contact rule on), "
                        f"{aucs[TADMP_DETECTOR]['mean']:.3f} without them, "
                        f"{aucs['force']['mean']:.3f} for a force threshold",
                "how": "the scene failures of section 9 (empty gripper, part dropped, part "
                       "slipping in the gripper, blocked hole, fixture higher or lower, grasp "
                       "tilt, a part on the rim under a light press); "
                       "the detectors offline on runs without recovery or watches",
            })  # fmt: skip
    paper = [
        {"quantity": "overall stage accuracy, one trial (Table II)", "paper": "95 %",
         "ours": f"{100 * m['intervals']['accuracy']:.1f} % (the model's QDA, trial "
                 f"{m['intervals']['trial']})",
         "how": "per-sample QDA against ground truth from contact and geometry"},
        {"quantity": "accuracy across trials (Table I)", "paper": "91.8 +- 5.4 % (6 trials)",
         "ours": f"{100 * q['mean']:.1f} +- {100 * q['std']:.1f} % (n = {q['n']}); with the filter "
                 f"{100 * f['mean']:.1f} +- {100 * f['std']:.1f} %; tadmp's phases "
                 f"{100 * ph['mean']:.1f} +- {100 * ph['std']:.1f} %",
         "how": "nominal runs varied by noise, friction +-20 %, grasp offset up to 0.3 mm"},
        {"quantity": "recovery under misalignment", "paper": "up to 3 mm",
         "ours": f"every run succeeded up to {rec['all_succeed_up_to_mm']:.0f} mm; at 3 mm "
                 + (f"{100 * three['success_rate']:.0f} % of {three['runs']}" if three else "n/a"),
         "how": "grasp offsets in 1 mm steps, 8 directions, paper spiral"},
        {"quantity": "Table II predicted intervals", "paper": "approach 0-16.36, alignment 16.36-32.34, "
         "insertion 32.34-38.0 s", "ours": ", ".join(f"{k} {v[0]}-{v[1]}" for k, v in ours_iv.items()) + " s",
         "how": "monotone fit of the per-sample prediction of one trial"},
    ]  # fmt: skip
    return [*paper, *rows]
