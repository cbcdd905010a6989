"""The model file: an NPZ archive of numeric arrays with a JSON metadata record.

The archive holds the fitted arrays of each part (``dmp.*``, ``classifier.*``, ``detector.*``,
``orientation.*``, and ``goal``, ``stage_starts``, ``stage_start_positions``) and ``__meta__``:
UTF-8 JSON with the format name, the schema version, every parameter, the stage names, facts about
the training and a SHA-256 of each array. It is read with ``allow_pickle=False``: a file from a
newer schema, a truncated or tampered file, or one carrying a pickle raises
:class:`~tadmp.errors.ModelFileError`, and loading can never execute code.

:func:`to_bytes` always writes the current schema, :data:`SCHEMA_VERSION`. :func:`from_bytes`
reads the current schema only, after lifting an older file's metadata through
:data:`UPGRADES`, one schema at a time; an older file loads as it was written.
"""

from __future__ import annotations

import copy
import hashlib
import io
import json
import zipfile
from collections.abc import Callable
from typing import Any

import numpy as np

from tadmp._version import __version__
from tadmp.core.anomaly import FailureDetector
from tadmp.core.calibration import Calibration
from tadmp.core.dmp import DMP
from tadmp.core.features import PAPER, feature_set
from tadmp.core.orientation import CartesianDMP
from tadmp.core.recovery import make_strategy
from tadmp.core.stages import StageClassifier
from tadmp.errors import DataError, ModelFileError, TadmpError
from tadmp.model.record import TaskModel

__all__ = ["FORMAT_NAME", "SCHEMA_VERSION", "UPGRADES", "from_bytes", "sha256", "to_bytes",
           "upgrade"]  # fmt: skip

FORMAT_NAME = "tadmp-model"
SCHEMA_VERSION = 8
"""The schema :func:`to_bytes` writes. 8: what the detector's held-out statistics set
(``params.detector.held_out``) and the sustained rule's scale (array ``detector.sustain_scale``;
absent: 1); 7: calibrated thresholds (``params.detector.
threshold_scale`` and ``params.calibration``: alpha, n, the runs' scores); 6: the rotational search's own parameters
(``params.recovery.rotational``); 5: stage phases (``params.classifier.phases``) and the
detector's ``sustain``; 4: the classifier's feature set (``params.features``); 3: an optional
orientation part (``params.orientation``, arrays ``orientation.*``); 2: the recovery strategy is
named (``params.recovery``); 1 stored the spiral's parameters as ``params.spiral``."""

Params = dict[str, Any]


def _from_1(p: Params) -> Params:
    """Schema 1 -> 2: the spiral was the only strategy; its parameters were ``params.spiral``."""
    p["recovery"] = {"strategy": "spiral", "params": p.pop("spiral", {})}
    return p


def _from_2(p: Params) -> Params:
    """Schema 2 -> 3: no orientation part."""
    p.setdefault("orientation", None)
    return p


def _from_3(p: Params) -> Params:
    """Schema 3 -> 4: the paper's features."""
    p.setdefault("features", list(PAPER))
    return p


def _from_4(p: Params) -> Params:
    """Schema 4 -> 5: one Gaussian per stage, no sustained rule."""
    p["classifier"].setdefault("phases", 1)
    p["detector"].setdefault("sustain", 0)
    return p


def _from_5(p: Params) -> Params:
    """Schema 5 -> 6: the rotational search's defaults."""
    p["recovery"].setdefault("rotational", {})
    return p


def _from_6(p: Params) -> Params:
    """Schema 6 -> 7: the thresholds as fitted, no calibration."""
    p["detector"].setdefault("threshold_scale", 1.0)
    p.setdefault("calibration", None)
    return p


def _from_7(p: Params) -> Params:
    """Schema 7 -> 8: thresholds held out whenever several demonstrations were given (the fit
    is done; the arrays hold its result), no sustained rule's scale."""
    p["detector"].setdefault("held_out", "all")
    return p


UPGRADES: dict[int, Callable[[Params], Params]] = {1: _from_1, 2: _from_2, 3: _from_3,
                                                   4: _from_4, 5: _from_5, 6: _from_6,
                                                   7: _from_7}  # fmt: skip
"""``UPGRADES[v]`` lifts the parameters of schema ``v`` to schema ``v + 1``. Files written since
this chain existed hold every key of their schema; older ones of the same number may lack the
keys that were written only when set, which the step into that schema fills as well."""


def upgrade(params: Params, version: int) -> Params:
    """The parameters ``params`` of schema ``version``, lifted to :data:`SCHEMA_VERSION` (a copy)."""
    p = copy.deepcopy(params)
    for v in range(version, SCHEMA_VERSION):
        p = UPGRADES[v](p)
    return _with_defaults(p)


def _with_defaults(p: Params) -> Params:
    """The keys that writers before the upgrade chain left out when they held their default
    (the features, the phases, the sustain, the rotational parameters), in a file of any schema
    from 2 on; the steps from 2 on only add what is missing, so they fill them."""
    for step in (_from_2, _from_3, _from_4, _from_5, _from_6):
        step(p)
    return p


def sha256(arr: np.ndarray) -> str:
    """The checksum of an array as the metadata records it (dtype, shape and bytes)."""
    a = np.ascontiguousarray(arr)
    h = hashlib.sha256()
    h.update(str(a.dtype).encode())
    h.update(str(a.shape).encode())
    h.update(a.tobytes())
    return h.hexdigest()


def _arrays(model: TaskModel) -> dict[str, np.ndarray]:
    arrays: dict[str, np.ndarray] = {
        "goal": model.goal,
        "stage_starts": model.stage_starts,
        "stage_start_positions": model.stage_start_positions,
    }
    for prefix, part in (("dmp", model.dmp), ("classifier", model.classifier),
                         ("detector", model.detector)):  # fmt: skip
        for name, arr in part.fitted_arrays().items():
            arrays[f"{prefix}.{name}"] = np.asarray(arr, dtype=np.float64)
    if model.orientation_dmp is not None:
        for name, arr in model.orientation_dmp.fitted_arrays().items():
            arrays[f"orientation.{name}"] = np.asarray(arr, dtype=np.float64)
    return arrays


def to_bytes(model: TaskModel) -> bytes:
    """The bytes of ``model``'s file, in the current schema."""
    arrays = _arrays(model)
    o = model.orientation_dmp
    meta = {
        "format": FORMAT_NAME,
        "schema_version": SCHEMA_VERSION,
        "tadmp_version": __version__,
        "stage_names": list(model.stage_names),
        "params": {
            "dmp": model.dmp.get_params(),
            "classifier": model.classifier.get_params(),
            "detector": model.detector.get_params(),
            "recovery": {
                "strategy": model.recovery_strategy,
                "params": model.recovery_params,
                "rotational": model.rotational_params,
            },
            "resume_stage": model.resume_stage,
            "orientation": None if o is None else o.get_params(),
            "features": list(model.features),
            "calibration": None if model.calibration is None else model.calibration.to_json(),
        },
        "info": model.info,
        "arrays": {
            name: {"shape": list(a.shape), "sha256": sha256(a)} for name, a in arrays.items()
        },
    }
    blob = np.frombuffer(json.dumps(meta, sort_keys=True).encode("utf-8"), dtype=np.uint8)
    buffer = io.BytesIO()
    np.savez(buffer, __meta__=blob, **arrays)  # type: ignore[arg-type]
    return buffer.getvalue()


def _read(blob: bytes, src: str) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The metadata and the arrays of a model file, verified."""
    if blob[:2] != b"PK":
        raise ModelFileError(
            "not a tadmp model file (not an NPZ archive; write one with 'tadmp train')", path=src
        )
    try:
        with np.load(io.BytesIO(blob), allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except ValueError as exc:
        if "pickle" in str(exc).lower():
            raise ModelFileError(
                "the file carries a pickled object; tadmp model files hold only numeric "
                "arrays and refuse pickles", path=src) from None  # fmt: skip
        raise ModelFileError(f"not a tadmp model file ({exc})", path=src) from None
    except (OSError, zipfile.BadZipFile, EOFError, KeyError) as exc:
        raise ModelFileError(
            f"not a readable model file (truncated or corrupt: {exc})", path=src
        ) from None
    if "__meta__" not in data:
        raise ModelFileError("no '__meta__' record: not a tadmp model file", path=src)
    try:
        meta = json.loads(data.pop("__meta__").tobytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, AttributeError) as exc:
        raise ModelFileError(f"metadata is not valid JSON ({exc})", path=src) from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT_NAME:
        found = meta.get("format") if isinstance(meta, dict) else None
        raise ModelFileError(f"format is {found!r}, expected {FORMAT_NAME!r}", path=src)
    version = meta.get("schema_version")
    if not isinstance(version, int) or version > SCHEMA_VERSION or version < 1:
        raise ModelFileError(
            f"schema version {version!r} is not supported by tadmp {__version__} (reads 1.."
            f"{SCHEMA_VERSION}); upgrade tadmp to read this file", path=src)  # fmt: skip
    listed = meta.get("arrays", {})
    if set(listed) != set(data):
        raise ModelFileError(
            f"arrays {sorted(set(listed) ^ set(data))} are missing or unexpected", path=src
        )
    for name, arr in data.items():
        if arr.dtype != np.float64 or sha256(arr) != listed[name].get("sha256"):
            raise ModelFileError(f"array {name!r} does not match its checksum (tampered?)",
                                 path=src)  # fmt: skip
    return meta, data


def from_bytes(blob: bytes, *, source: str = "<bytes>") -> TaskModel:
    """Verify and read the bytes of a model file of any supported schema; ``source`` names them
    in errors."""
    meta, data = _read(blob, source)
    try:
        params = upgrade(meta["params"], meta["schema_version"])
        return _model(meta, params, data)
    except (TadmpError, KeyError, TypeError, ValueError, IndexError) as exc:
        raise ModelFileError(f"inconsistent model contents: {exc}", path=source) from None


def _model(meta: dict[str, Any], params: Params, data: dict[str, np.ndarray]) -> TaskModel:
    """The model of current-schema ``params`` and the verified arrays."""

    def part(prefix: str) -> dict[str, np.ndarray]:
        return {k.split(".", 1)[1]: v for k, v in data.items() if k.startswith(prefix + ".")}

    names = tuple(str(s) for s in meta["stage_names"])
    dmp = DMP.from_arrays(params["dmp"], part("dmp"))
    clf = StageClassifier.from_arrays(params["classifier"], part("classifier"))
    det = FailureDetector.from_arrays(params["detector"], part("detector"))
    if clf.n_stages_ != len(names) or det.means_.shape[0] != len(names):
        raise DataError(f"{len(names)} stage names but the parts have {clf.n_stages_} stages")
    K = len(names)
    shapes = {"goal": (3,), "stage_starts": (K,), "stage_start_positions": (K, 3)}
    for name, shape in shapes.items():
        if data[name].shape != shape:
            raise DataError(f"{name} has shape {data[name].shape}, expected {shape}")
    resume = params.get("resume_stage")
    if resume is not None and resume not in names:
        raise DataError(f"resume_stage {resume!r} is not one of {list(names)}")
    recovery = params["recovery"]
    # a ConfigError (unknown strategy or parameter): a ModelFileError to the caller
    make_strategy(recovery["strategy"], recovery["params"])
    rotational = dict(recovery["rotational"])
    if rotational:
        make_strategy("rotational", rotational)
    features = feature_set(params["features"])
    if 3 * len(features) != clf.n_features_in_:
        raise DataError(f"the classifier takes {clf.n_features_in_} features, the feature "
                        f"set {list(features)} has {3 * len(features)}")  # fmt: skip
    o = params["orientation"]
    cal = params["calibration"]
    calibration = None if cal is None else Calibration.from_json(cal)
    if calibration is not None and calibration.scale != det.threshold_scale:
        raise DataError(f"the calibration's scale {calibration.scale} is not the detector's "
                        f"threshold_scale {det.threshold_scale}")  # fmt: skip
    return TaskModel(
        dmp=dmp, classifier=clf, detector=det, stage_names=names, goal=data["goal"],
        stage_starts=data["stage_starts"], stage_start_positions=data["stage_start_positions"],
        resume_stage=resume, recovery_strategy=str(recovery["strategy"]),
        recovery_params=dict(recovery["params"]), rotational_params=rotational,
        info=dict(meta.get("info", {})),
        orientation_dmp=None if o is None else CartesianDMP.from_arrays(o, part("orientation")),
        features=features, calibration=calibration,
    )  # fmt: skip
