"""``tadmp tune``: the recovery searches' and the detector's parameters, optimised on simulated runs.

Every candidate runs the same cases in the simulator: misaligned grasps (lateral offsets in
several directions, the paper's spiral recovering them; grasp yaw with and without an offset, the
executor's default rule running the rotational search from the torque) and nominal runs (small
grasp offsets within the clearance, friction and noise varied, as ``evaluate``'s classification
trials). The objective is the mean recovery time of the misaligned cases, a failed case counting
as :data:`FAILED_S`; two constraints keep it honest: no fewer successes than the model's own
parameters and no more false alarms on the nominal runs. Optuna's TPE sampler (seeded: the same
arguments give the same study) proposes the candidates, the model's own parameters first.

Tuned (:data:`SPACE`): the spiral's ``k`` (radius growth, m/s), ``omega`` (rad/s) and
``contact_force_n`` (N); the rotational search's ``yaw_period_s`` (s), ``yaw_growth`` (rad a
sweep), ``centre_gain`` and ``contact_force_n`` (N); the detector's ``n_sigma``, ``persistence``
(samples) and ``force_margin``.
"""

# mypy: disable-error-code="no-untyped-def"

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from tadmp._files import atomic_write
from tadmp.config import SIM
from tadmp.errors import ConfigError
from tadmp.eval.cluster import trial_pool
from tadmp.eval.trials import TrialSpec, compute_trial, trial
from tadmp.model import TaskModel

__all__ = ["FAILED_S", "SPACE", "tune", "tune_cases"]

FAILED_S = 60.0
"""The recovery time (s) a misaligned case that does not succeed counts as."""

MISALIGNED = ("recovery", "rotational")
"""The experiments of :func:`tune_cases` whose recovery time is the objective (lateral offsets
searched by the spiral; grasp yaw, by the rotational search)."""
KIND_NAMES = {"recovery": "lateral offsets (the spiral)",
              "rotational": "grasp yaw (the rotational search)"}  # fmt: skip

SPACE: dict[str, tuple[str, float, float]] = {
    "spiral.k": ("log", 1e-4, 2e-3),
    "spiral.omega": ("log", 0.5, 8.0),
    "spiral.contact_force_n": ("float", 3.0, 12.0),
    "detector.n_sigma": ("float", 3.0, 12.0),
    "detector.persistence": ("int", 1, 50),
    "detector.force_margin": ("float", 1.0, 1.6),
    "rotational.yaw_period_s": ("log", 0.5, 4.0),
    "rotational.yaw_growth": ("log", math.radians(0.5), math.radians(6.0)),
    "rotational.centre_gain": ("log", 0.05, 1.0),
    "rotational.contact_force_n": ("float", 3.0, 12.0),
}
"""What is tuned: name -> (kind, low, high); ``log`` is a float sampled on a log scale. The
``rotational.*`` values are the rotational search's (the executor's ``auto`` rule runs it at a
failure with a torque); they go into the model's ``rotational_params``."""

ROTATIONAL_CASES = {
    # (grasp yaw deg, lateral offset mm, its direction deg)
    (True, False): ((6.0, 2.0, 45.0), (-6.0, 0.0, 0.0)),
    (True, True): ((8.0, 0.0, 0.0), (-4.0, 3.0, 200.0)),
    (False, False): tuple((y, o, 90.0) for y in (-8.0, -4.0, 4.0, 8.0) for o in (0.0, 3.0)),
    (False, True): tuple((y, o, 300.0) for y in (-10.0, -6.0, 6.0, 10.0) for o in (0.0, 2.0)),
}
"""The grasp-yaw cases of :func:`tune_cases`, by (quick, validation)."""


def tune_cases(quick: bool, validation: bool = False) -> list[TrialSpec]:
    """The simulated cases every candidate runs: misaligned grasps (``recovery``: lateral offsets,
    the spiral; ``rotational``: grasp yaw and offsets, the executor's default rule, which runs
    the rotational search) and nominal runs. With
    ``validation``: other offsets, directions and seeds, run only by the model's own parameters
    and the tuned ones, to show what the tuning does beyond its cases."""
    offsets: tuple[float, ...]
    dirs: tuple[float, ...]
    if validation:
        offsets, dirs, n_nominal, first = (
            ((1.0, 3.0, 5.0), (45.0, 225.0), 2, 3000) if quick
            else ((1.0, 2.0, 3.0, 4.0, 5.0, 6.0), (45.0, 165.0, 285.0), 6, 3000)
        )  # fmt: skip
    else:
        offsets, dirs, n_nominal, first = (
            ((3.0,), (0.0, 135.0), 2, 2000) if quick
            else ((2.0, 3.0, 5.0), (0.0, 120.0, 240.0), 6, 2000)
        )  # fmt: skip
    specs = [trial("recovery", f"spiral_{off:.0f}mm_{d:.0f}deg", offset_mm=off, direction_deg=d,
                       seed=11 + first, strategy="spiral") for off in offsets for d in dirs]  # fmt: skip
    specs += [trial("rotational", f"yaw{yaw:+.0f}deg_{off:.0f}mm_{d:.0f}deg", offset_mm=off,
                        direction_deg=d, yaw_deg=yaw, seed=13 + first, strategy="auto")
              for yaw, off, d in ROTATIONAL_CASES[quick, validation]]  # fmt: skip
    for i in range(n_nominal):
        rng = np.random.default_rng(first + i)
        specs.append(trial("nominal", f"nominal{i:02d}", offset_mm=float(rng.uniform(0.0, 0.3)),
                               direction_deg=float(rng.uniform(0, 360)),
                               friction=SIM.friction * float(rng.uniform(0.8, 1.2)),
                               noise_n=float(rng.uniform(0.02, 0.2)), seed=first + 100 + i,
                               strategy="spiral"))  # fmt: skip
    return specs


def _current(model: TaskModel) -> dict[str, float]:
    """The model's own values of :data:`SPACE`, clipped into its ranges."""
    from tadmp.core.recovery import RotationalSearch, SpiralSearch

    own = model.recovery_params if model.recovery_strategy == "spiral" else {}
    sp = SpiralSearch(**own).get_params()
    rot = RotationalSearch(**model.rotational_params).get_params()
    det = model.detector
    raw = {"spiral.k": sp["k"], "spiral.omega": sp["omega"], "spiral.contact_force_n": sp["contact_force_n"],
           "detector.n_sigma": det.n_sigma, "detector.persistence": det.persistence,
           "detector.force_margin": 1.0 if det.force_margin is None else det.force_margin,
           **{f"rotational.{k}": rot[k] for k in ("yaw_period_s", "yaw_growth", "centre_gain",
                                                  "contact_force_n")}}  # fmt: skip
    out = {}
    for name, (kind, lo, hi) in SPACE.items():
        v = min(max(float(raw[name]), lo), hi)
        out[name] = int(round(v)) if kind == "int" else v
    return out


def _apply(model: TaskModel, values: dict[str, float]) -> TaskModel:
    spiral = {**model.recovery_params} if model.recovery_strategy == "spiral" else {}
    rotational = {**model.rotational_params}
    det: dict[str, Any] = {}
    for name, v in values.items():
        part, key = name.split(".", 1)
        if part == "spiral":
            spiral[key] = float(v)
        elif part == "rotational":
            rotational[key] = float(v)
        else:
            det[key] = int(v) if key == "persistence" else float(v)
    return dataclasses.replace(model, recovery_strategy="spiral", recovery_params=spiral,
                               rotational_params=rotational,
                               detector=model.detector.with_params(**det))  # fmt: skip


def _score(records: dict[str, dict[str, Any]], specs: list[TrialSpec]) -> dict[str, Any]:
    def cost(r: dict[str, Any]) -> float:
        if r["success"] and r["recovery"]["succeeded"]:
            return float(r["recovery"]["duration_s"])
        return 0.0 if r["success"] and not r["failure_detected"] else FAILED_S

    groups = {g: [cost(records[s.key]["summary"]) for s in specs if s.experiment == g]
              for g in MISALIGNED}  # fmt: skip
    mis = [records[s.key]["summary"] for s in specs if s.experiment in MISALIGNED]
    nom = [records[s.key]["summary"] for s in specs if s.experiment == "nominal"]
    times = [t for g in MISALIGNED for t in groups[g]]
    return {
        "objective_s": float(np.mean(times)) if times else 0.0,
        "objective_by_kind_s": {g: float(np.mean(v)) for g, v in groups.items() if v},
        "successes": int(sum(r["success"] for r in mis)),
        "n_misaligned": len(mis),
        "false_alarms": int(sum(r["failure_detected"] for r in nom)),
        "n_nominal": len(nom),
        "nominal_successes": int(sum(r["success"] for r in nom)),
        "cases": {s.name: {"success": records[s.key]["summary"]["success"],
                           "failure_detected": records[s.key]["summary"]["failure_detected"],
                           "recovery_s": records[s.key]["summary"]["recovery"]["duration_s"]}
                  for s in specs},
    }  # fmt: skip


def tune(
    model_path: Path,
    out_path: Path,
    *,
    quick: bool = False,
    trials: int | None = None,
    jobs: int | None = None,
    ray: str | None = None,
    seed: int = 0,
    cases: list[TrialSpec] | None = None,
    held_out: list[TrialSpec] | None = None,
    progress: Callable[[int, int, dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Tune ``model_path``'s spiral and detector parameters; write the tuned model to
    ``out_path`` and its report beside it (``<out>.tune.json``, ``<out>.tune.md``), atomically.

    ``trials``: candidates (default 30, 8 with ``quick``), the model's own parameters first.
    ``cases`` and ``held_out``: the simulated cases (default :func:`tune_cases`; experiments
    ``"recovery"`` and ``"nominal"``). ``jobs`` and ``ray``: where the simulated runs go (see
    :func:`tadmp.eval.cluster.trial_pool`). Returns the report.
    """
    import optuna

    n_trials = (8 if quick else 30) if trials is None else int(trials)
    if n_trials < 1:
        raise ConfigError(f"trials must be at least 1, got {trials}")
    model = TaskModel.load(model_path)
    specs = tune_cases(quick) if cases is None else list(cases)
    held = tune_cases(quick, validation=True) if held_out is None else list(held_out)
    base = _current(model)
    t0 = time.perf_counter()
    history: list[dict[str, Any]] = []
    with trial_pool(jobs=jobs, ray=ray) as pool:

        def run(values: dict[str, float], cases: list[TrialSpec] = specs) -> dict[str, Any]:
            blob = _apply(model, values).to_bytes()
            futures = {s.key: pool.submit(compute_trial, blob, s) for s in cases}
            return _score({k: f.result()[0] for k, f in futures.items()}, cases)

        before = run(base)

        def objective(trial: optuna.Trial) -> float:
            values: dict[str, float] = {}
            for name, (kind, lo, hi) in SPACE.items():
                if kind == "int":
                    values[name] = trial.suggest_int(name, int(lo), int(hi), log=True)
                else:
                    values[name] = trial.suggest_float(name, lo, hi, log=kind == "log")
            res = before if values == base else run(values)
            trial.set_user_attr("result", res)
            # constraints <= 0 are met: no fewer successes, no more false alarms, than before
            cons = [float(before["successes"] - res["successes"]),
                    float(res["false_alarms"] - before["false_alarms"])]  # fmt: skip
            trial.set_user_attr("constraints", cons)
            # the sampler prefers feasible candidates (a constraint <= 0 is met)
            trial.set_constraint("fewer_successes", cons[0])
            trial.set_constraint("more_false_alarms", cons[1])
            history.append({"number": trial.number, "values": values, **{k: res[k] for k in
                            ("objective_s", "successes", "false_alarms")}})  # fmt: skip
            if progress:
                progress(trial.number + 1, n_trials, history[-1])
            return float(res["objective_s"])

        sampler = optuna.samplers.TPESampler(seed=seed)
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        study = optuna.create_study(direction="minimize", sampler=sampler)
        study.enqueue_trial(base)
        study.optimize(objective, n_trials=n_trials)
        feasible = [t for t in study.trials if all(c <= 0 for c in t.user_attrs["constraints"])]
        best = min(feasible, key=lambda t: (t.value, t.number))  # the base trial is feasible
        values = {name: best.params[name] for name in SPACE}
        after = best.user_attrs["result"]
        validation = {"before": run(base, held), "after": run(values, held)}
    tuned = _apply(model, values)
    tuned.info = {**tuned.info, "tuned": {"values": values, "objective_s": after["objective_s"],
                                          "before_objective_s": before["objective_s"]}}  # fmt: skip
    tuned.save(out_path)
    report = {
        "model": str(model_path), "tuned_model": str(out_path), "quick": quick,
        "trials": n_trials, "seed": seed, "space": SPACE, "failed_case_s": FAILED_S,
        "before": {"values": base, **before}, "after": {"values": values, **after},
        "best_trial": best.number, "validation": validation, "history": history,
        "wall_time_s": time.perf_counter() - t0,
    }  # fmt: skip
    with atomic_write(out_path.with_name(out_path.name + ".tune.json"), "w") as fh:
        json.dump(report, fh, indent=2, default=float)
    with atomic_write(out_path.with_name(out_path.name + ".tune.md"), "w") as fh:
        fh.write(_markdown(report))
    return report


def _markdown(r: dict[str, Any]) -> str:
    b, a = r["before"], r["after"]
    lines = [
        "# tadmp tune", "",
        f"{r['trials']} candidates (Optuna TPE, seed {r['seed']}), {len(b['cases'])} simulated "
        f"cases each; best: candidate {r['best_trial']} ({r['wall_time_s']:.0f} s in all).", "",
        "| parameter | before | after |", "|---|---|---|",
        *[f"| {k} | {b['values'][k]:.4g} | {a['values'][k]:.4g} |" for k in SPACE],
        "", "| | before | after |", "|---|---|---|",
        f"| mean recovery time of the misaligned cases (failed = {r['failed_case_s']:.0f} s) | "
        f"{b['objective_s']:.2f} s | {a['objective_s']:.2f} s |",
        *[f"| of which {KIND_NAMES[g]} | {b['objective_by_kind_s'][g]:.2f} s | "
          f"{a['objective_by_kind_s'][g]:.2f} s |" for g in b["objective_by_kind_s"]],
        f"| misaligned cases that succeed | {b['successes']}/{b['n_misaligned']} | "
        f"{a['successes']}/{a['n_misaligned']} |",
        f"| false alarms on nominal runs | {b['false_alarms']}/{b['n_nominal']} | "
        f"{a['false_alarms']}/{a['n_nominal']} |",
        "", "| case | before: success, recovery [s] | after |", "|---|---|---|",
    ]  # fmt: skip
    v = r["validation"]

    def cell(c: dict[str, Any]) -> str:
        return f"{'yes' if c['success'] else 'no'}, {c['recovery_s']:.2f}"

    lines += [f"| {n} | {cell(b['cases'][n])} | {cell(a['cases'][n])} |" for n in b["cases"]]
    vb, va = v["before"], v["after"]
    lines += [
        "", "## Held-out cases (other offsets, directions and seeds)", "",
        "| | before | after |", "|---|---|---|",
        f"| mean recovery time | {vb['objective_s']:.2f} s | {va['objective_s']:.2f} s |",
        f"| misaligned cases that succeed | {vb['successes']}/{vb['n_misaligned']} | "
        f"{va['successes']}/{va['n_misaligned']} |",
        f"| false alarms on nominal runs | {vb['false_alarms']}/{vb['n_nominal']} | "
        f"{va['false_alarms']}/{va['n_nominal']} |",
        "", "| case | before | after |", "|---|---|---|",
        *[f"| {n} | {cell(vb['cases'][n])} | {cell(va['cases'][n])} |" for n in vb["cases"]],
    ]  # fmt: skip
    return "\n".join(lines) + "\n"
