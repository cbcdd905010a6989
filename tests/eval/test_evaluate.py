"""`tadmp evaluate --quick`: report structure, metrics sections, determinism of the plan, resume."""

import importlib.util
import json

import pytest

pytest.importorskip("mujoco")
pytest.importorskip("matplotlib")
pytest.importorskip("hmmlearn")

from markdown_tables import ragged, tables
from tadmp.cli import main
from tadmp.eval.baselines import PHASED
from tadmp.eval.experiments import build_specs

# the first test builds the quick evaluation (2 demonstrations, about 66 simulated trials): its
# time is the fixture's, over pytest-timeout's default of 300 s on a slow or busy machine
pytestmark = pytest.mark.timeout(900)

SECTIONS = ("demonstration", "classification", "intervals", "goals", "detection", "recovery", "summary",
            "rotational", "failures",
            "demonstrations", "across_demonstrations")


# on a local Ray instance when Ray is installed (the test extra has it); the resume below then runs
# in local processes and must find every trial: the models, learnt here, are the same bytes
RAY = ["--ray"] if importlib.util.find_spec("ray") is not None else []


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("eval")
    assert main(["evaluate", "--quick", "--out", str(out), "--json", *RAY]) == 0
    return out


def test_report_and_metrics_hold_every_section(quick):
    metrics = json.loads((quick / "metrics.json").read_text())
    for key in SECTIONS:
        assert key in metrics, key
    report = (quick / "report.md").read_text()
    for title in ("## 1. Demonstration", "## 2. Stage classification", "## 3. Stage intervals",
                  "## 4. Goal generalisation", "## 5. Failure detection", "## 6. Recovery",
                  "## 7. Summary", "## 8. Grasp yaw", "## 9. Failures without excess force"):  # fmt: skip
        assert title in report
    # every table: as many cells in each row as its header names (a name missing once shifted
    # every per-trial value under the wrong classifier), and the per-trial columns name the
    # classifiers of the summary above them
    assert ragged(report) == []
    by_header = {tuple(h[:1]): h for _, h, _ in tables(report)}
    assert by_header[("trial",)][4:] == [metrics["labels"][k] for k in metrics["classification"]["accuracy"]]
    # the report references every figure it wrote, and every figure exists
    for png in quick.glob("*.png"):
        assert f"({png.name})" in report, png.name
    for name in ("classification.png", "recovery.png", "n_sigma_sweep.png", "goals.png", "demonstration.png",
                 "roc.png"):
        assert (quick / name).stat().st_size > 5000
    acc = metrics["classification"]["accuracy"]
    from tadmp.eval.names import CLASSIFIERS, LABELS, VARIANTS

    assert list(acc) == list(CLASSIFIERS) and PHASED in acc  # keyed by identifiers
    assert acc["qda_paper"]["mean"] > 0.9
    # every key has its display name in the file, and the report shows the names, not the keys
    assert metrics["labels"] == LABELS and set(metrics["detection"]["variants"]) == set(VARIANTS)
    assert f"| {CLASSIFIERS['naive_bayes']} |" in report and "| naive_bayes |" not in report
    by_offset = {r["offset_mm"]: r for r in metrics["recovery"]["norecovery"]}
    assert by_offset[3.0]["success_rate"] == 0.0  # a 3 mm offset jams without recovery
    assert {r["offset_mm"]: r for r in metrics["recovery"]["paper"]}[3.0]["success_rate"] == 1.0
    # detection: jams are the misaligned no-recovery runs that did not go in, counted apart
    det = metrics["detection"]["variants"]
    default = det["tadmp"]
    went_in = sum(r["runs"] * r["success_rate"] for r in metrics["recovery"]["norecovery"]
                  if r["offset_mm"] >= 1.5)  # fmt: skip
    assert default["n_went_in"] == round(went_in) and default["n_jams"] >= 1
    assert default["detection_rate"] == 1.0
    assert default["went_in_flagged"] <= det["tolerant_10"]["went_in_flagged"]
    # calibrated on simulated successes: a scale of at least 1, the conformal quantile of the
    # recorded scores, so never more alarms (nor more jams flagged) than the variant it scales
    from tadmp.core.calibration import conformal_scale
    from tadmp.eval.calibration import CALIBRATED

    for name, of in CALIBRATED.items():
        c = metrics["detection"]["calibration"][name]
        assert c["n"] == 4 and c["quantile"] == conformal_scale(c["scores"], c["alpha"])
        assert c["scale"] == max(1.0, c["quantile"])
        assert det[name]["false_alarm_rate"] <= det[of]["false_alarm_rate"]
        assert det[name]["detection_rate"] <= det[of]["detection_rate"]
        assert f"`detection.calibration.{name}`" in report
    # the default rule recovers a 3 mm offset too (the rotational search, from the torque)
    assert {r["offset_mm"]: r for r in metrics["recovery"]["auto"]}[3.0]["success_rate"] == 1.0
    # grasp yaw: 6 deg jams without recovery and with the paper's spiral; the default rule
    # recovers it, alone and with a 4 mm offset
    rot = metrics["rotational"]
    yaw6 = {m: {r["yaw_deg"]: r for r in rot[m]["by_yaw"]}[6.0] for m in rot}
    assert yaw6["norecovery"]["success_rate"] == 0.0 and yaw6["spiral"]["success_rate"] == 0.0
    assert yaw6["auto"]["success_rate"] == 1.0 and yaw6["auto"]["runs"] == 2
    assert rot["auto"]["recovery_time_s_max"] < 15.0
    # the detectors side by side: a ROC per detector over both causes; tadmp's default operating
    # point is the one section 5's variant table measures
    from tadmp.eval.experiments import DETECTORS

    roc, delay, fa = (metrics["detection"][k] for k in ("roc", "delay", "false_alarms"))
    assert set(roc) == set(DETECTORS)
    for name in DETECTORS:
        assert 0.0 <= roc[name]["auc"] <= 1.0 and set(roc[name]["by_cause"]) == {"lateral offset", "grasp yaw"}
        assert roc[name]["by_cause"]["grasp yaw"]["n_failures"] >= 1
    tadmp_name = "tadmp"
    assert fa[tadmp_name]["runs_flagged"] == round(default["false_alarm_rate"] * default["n_nominal"])
    assert delay[tadmp_name]["by_cause"]["lateral offset"]["detected"] == round(default["detection_rate"] * default["n_jams"])
    assert roc[tadmp_name]["by_cause"]["lateral offset"]["n_failures"] == default["n_jams"]
    assert "### Against baseline detectors" in report
    # the scene's failures: the set-up's are aborted with their own reason and no contact
    # search; a force threshold misses the quiet ones that the contact watch names
    from tadmp.eval.failures import EXPECTED
    from tadmp.eval.names import WATCH_DETECTOR
    from tadmp.eval.plan import FAILURE_GRID

    f = metrics["failures"]
    assert set(f["classes"]) == set(FAILURE_GRID["quick"]) == set(EXPECTED) - {"fixture_low"}
    for name in ("no_peg", "fixture_high", "blocked"):
        c = f["classes"][name]
        assert c["right_outcome"] == c["runs"] and c["search_started"] == 0
        assert set(f["confusion"][name]) <= set(EXPECTED[name])
    for name in ("fixture_high", "blocked"):  # flagged and aborted
        assert f["classes"][name]["flagged"] == f["classes"][name]["runs"]
    # nothing touched on the way, nor by the probe below the goal: no_contact, and no search
    assert f["confusion"]["no_peg"] == {"no_contact": f["classes"]["no_peg"]["runs"]}
    assert all("done, short" not in row for row in f["confusion"].values())  # never a silent end
    # without the watch the same quiet runs end done, short of the depth
    assert f["classes"]["no_peg"]["without_watch"]["done_short"] >= 1
    roc = f["detectors"]["roc"]
    assert roc[WATCH_DETECTOR]["by_cause"]["no_peg"]["auc"] == 1.0
    assert f["detectors"]["delay"]["force"]["by_cause"]["no_peg"]["detected"] == 0
    assert f["diagnosis_accuracy"] == 1.0
    # the sensed stage changes once per boundary; the classifier per sample, many times
    sc = metrics["classification"]["stage_changes"]
    assert sc["runs_one_per_boundary"] == sc["n"] == 4 and sc["boundaries"] == 2
    assert sc["per_sample"]["median"] > 2 and "`classification.stage_changes`" in report


def test_every_experiment_runs_on_several_demonstrations(quick):
    metrics = json.loads((quick / "metrics.json").read_text())
    demos = metrics["demonstrations"]
    assert [d["seed"] for d in demos] == [0, 1]  # --quick: 2 by default
    assert demos[0]["model_sha256_12"] != demos[1]["model_sha256_12"]  # each its own model
    assert metrics["n_trials"] == 2 * len(build_specs(True, 20))
    h0 = demos[0]["metrics"]
    acc0 = metrics["classification"]["accuracy"]
    assert h0["stage_accuracy_mean"] == acc0[PHASED]["mean"]  # the top level is demonstration 0's
    assert h0["stage_accuracy_paper_mean"] == acc0["qda_paper"]["mean"]
    across = metrics["across_demonstrations"]
    accs = [d["metrics"]["stage_accuracy_mean"] for d in demos]
    assert across["stage_accuracy_mean"]["mean"] == pytest.approx(sum(accs) / 2)
    assert across["stage_accuracy_mean"]["min"] == min(accs)
    fa = across["false_alarms"]
    assert fa["of"] == sum(d["metrics"]["n_nominal"] for d in demos) == 8
    assert fa["count"] == sum(d["metrics"]["false_alarms"] for d in demos)
    assert across["jams_flagged"]["count"] == across["jams_flagged"]["of"]  # every jam flagged
    report = (quick / "report.md").read_text()
    assert "## 0. Across demonstrations" in report and "| seed 1 |" in report
    assert any(r["quantity"].startswith("stage accuracy across 2 demonstrations")
               for r in metrics["summary"])  # fmt: skip


def test_resume_runs_nothing_again(quick, capsys):
    trial_files = sorted(quick.glob("trials/*/*.json"))
    assert trial_files
    stamps = {p: p.stat().st_mtime_ns for p in trial_files}
    assert main(["evaluate", "--quick", "--out", str(quick), "--json", "--jobs", "2"]) == 0
    rec = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert rec["wall_time_s"] < 60
    assert {p: p.stat().st_mtime_ns for p in trial_files} == stamps
    assert sorted(quick.glob("trials/*/*.json")) == trial_files  # the same models: no new trial


def test_plan_is_deterministic_and_picklable():
    import pickle

    a, b = build_specs(False, 20), build_specs(False, 20)
    assert a == b
    assert len({s.key for s in a}) == len(a)
    assert pickle.loads(pickle.dumps(a[0])) == a[0]
