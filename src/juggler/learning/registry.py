"""Learners by name or by import path: what the command line and stored sessions use.

``LEARNERS`` is the one list of the built-in learners: the command line's choices, the
contract tests and the docs derive from it. A learner is named by

- its registered name, ``"polynomial"``;
- an import path, ``"my_package.my_module:MyLearner"``;
- a Python file and a class in it, ``"path/to/my_learner.py:MyLearner"``.

Any class that follows the learner contract (:class:`juggler.learning.base.Learner`: a
subclass, or a class with the same methods) can be used. Parameters are given by keyword;
:func:`describe_learner` turns a learner back into plain JSON (its spec and parameters), which
:func:`learner_from_description` rebuilds, so a stored practice session can be refitted.
"""

from __future__ import annotations

import copy
import hashlib
import importlib
import importlib.util
import inspect
import re
import sys
import tomllib
import traceback
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from juggler.learning.base import Learner
from juggler.learning.constant import ConstantCorrectionLearner
from juggler.learning.gp import GaussianProcessLearner
from juggler.learning.lookup import LookupTableLearner
from juggler.learning.lwr import LocallyWeightedRegressionLearner
from juggler.learning.newton import NewtonCorrectionLearner
from juggler.learning.no_learning import NoLearner
from juggler.learning.polynomial import PolynomialStateLearner
from juggler.learning.rls import RecursiveLeastSquaresLearner
from juggler.learning.schedule import ByHitIndex
from juggler.learning.sweet_spot import SweetSpotLearner

LEARNERS: dict[str, type[Learner]] = {
    cls.name: cls
    for cls in (
        NoLearner,
        ConstantCorrectionLearner,
        LookupTableLearner,
        PolynomialStateLearner,
        ByHitIndex,
        NewtonCorrectionLearner,
        LocallyWeightedRegressionLearner,
        RecursiveLeastSquaresLearner,
        GaussianProcessLearner,
        SweetSpotLearner,
    )
}
"""Every built-in learner class, keyed by its ``name``."""

SOURCES: dict[str, str] = {
    "none": "Aboaf, Drucker & Atkeson (1989), section 3: the robot before learning",
    "constant": "Aboaf, Drucker & Atkeson (1989), equations 4-6",
    "lookup": "Aboaf, Drucker & Atkeson (1989), section 4 (look-up tables, Figure 5)",
    "polynomial": "Aboaf, Drucker & Atkeson (1989), equation 7 and section 4",
    "by_hit_index": "Aboaf, Drucker & Atkeson (1989), sections 3.2 and 4",
    "newton": "Ploeger & Peters (2026), Task-Error Residual Learning for Real-Robot Five-Ball "
              "Juggling, arXiv:2606.16978 (fixed-Jacobian Newton updates)",
    "lwr": "Atkeson, Moore & Schaal (1997), Locally Weighted Learning for Control",
    "rls": "Ljung & Soderstrom (1983); Astrom & Wittenmark, Adaptive Control, ch. 2",
    "gp": "Rasmussen & Williams (2006), Gaussian Processes for Machine Learning, ch. 2, 5",
    "sweetspot": "Box & Wilson (1951), On the experimental attainment of optimum conditions "
                 "(the peak of a fitted quadratic response surface)",
}
"""Where each built-in learner comes from, for ``juggler learners``."""

CONTRACT = ("propose_aim", "update", "reset", "fit", "is_fitted")
"""What a learner class must have (``fit`` comes with subclassing ``Learner``)."""

CALLED_AS = {"propose_aim": ("target", "state"), "update": ("record",), "fit": ("records",),
             "reset": ()}
"""How juggler calls each method (by position): a class whose method cannot be called so is
refused when it is named, not by a TypeError from inside a run."""

PYTHON_SPELLINGS = re.compile(
    r"(?i:true|false)|(?!none$)(?i:none)|[+-]?(\d+\.|\.\d+)([eE][+-]?\d+)?|[(\[{].*")
"""``--param`` values that are not TOML but Python (``False``, ``None``, ``.5``, ``5.``,
``(0.1, 0, 0)``, ``[.1, 0, 0]``): read as text they would be a string, ``"False"`` being
true. Lowercase ``none`` is not among them: it is the no-learning learner's name
(``--param base=none``), and TOML has no null it could be mistaken for."""


class LearnerSpecError(ValueError):
    """A learner name, import path or parameter that cannot be used (one-line message)."""


USER_LEARNERS: dict[str, tuple[str, str]] = {}
"""Every user learner module loaded in this process, by module name: (its source file,
resolved; the spec it was loaded by). :func:`learner_fault` tells a bug in a user's learner
from one in juggler by the code its traceback passes through."""

USER_CODE_NOTE = "juggler: raised in the code of user module "
"""How a worker process marks an exception raised in a user learner's code
(:func:`note_user_code`), whose frames there have no file name."""


def learner_class(spec: str) -> type:
    """The learner class named by ``spec``: a registered name, ``module:Class`` or
    ``file.py:Class``.

    Raises
    ------
    LearnerSpecError
        If no such learner exists, the module or file cannot be imported, or the class does
        not follow the learner contract; the message says which.
    """
    if not isinstance(spec, str):
        raise LearnerSpecError(f"A learner is named by a string (a registered name, "
                               f"module:Class or file.py:Class), got {spec!r}.")
    if spec in LEARNERS:
        return LEARNERS[spec]
    if ":" not in spec:
        valid = ", ".join(repr(known) for known in LEARNERS)
        raise LearnerSpecError(f"Unknown learner {spec!r}. Valid names: {valid}; or give "
                               "your own class as module:Class or path/to/file.py:Class.")
    where, _, class_name = spec.rpartition(":")
    if where == "__main__" and not hasattr(sys.modules.get("__main__"), class_name):
        raise LearnerSpecError(f"Learner {spec!r}: it was defined in the script that practised "
                               "(__main__), which this process is not: put the class in a file "
                               "and name it path/to/file.py:Class")
    module = _import_learner_module(where, spec)
    cls = getattr(module, class_name, None)
    if cls is None:
        raise LearnerSpecError(f"Learner {spec!r}: {where} has no class {class_name!r}.")
    if not isinstance(cls, type):
        raise LearnerSpecError(f"Learner {spec!r}: {class_name} in {where} is a "
                               f"{type(cls).__name__}, not a class.")
    missing = [member for member in CONTRACT if not hasattr(cls, member)]
    if missing:
        raise LearnerSpecError(f"Learner {spec!r} does not follow the learner contract: it "
                               f"has no {', '.join(missing)} (subclass "
                               "juggler.learning.Learner).")
    if inspect.isabstract(cls):
        abstract = ", ".join(sorted(cls.__abstractmethods__))
        raise LearnerSpecError(f"Learner {spec!r} leaves abstract: {abstract}.")
    _check_signatures(spec, cls)
    if where.endswith(".py") and "__juggler_spec__" not in cls.__dict__:
        # The class's name for the stores, carried by the class itself: a worker process
        # gets the class by value (cloudpickle), without the file it was loaded from.
        cls.__juggler_spec__ = f"{module.__file__}:{cls.__qualname__}"
    if module.__name__.partition(".")[0] != "juggler":
        # Its code's fingerprint, carried the same way (a worker may not have the file).
        cls.__juggler_source_sha256__ = _file_sha256(getattr(module, "__file__", None))
    return cls


def _file_sha256(filename: str | None) -> str | None:
    try:
        return hashlib.sha256(Path(filename).read_bytes()).hexdigest() if filename else None
    except OSError:
        return None


def learner_sources(learner: Any) -> dict[str, str] | None:
    """``{spec: sha256 of its source file}`` for each user learner class in ``learner`` (it,
    and any learner among its parameters), or None when every one is juggler's own (juggler's
    version names their code). A stored session records it, so that ``evaluate`` and
    ``--resume`` refuse a learner whose file has changed since it practised: they would fit
    another learner's code to the hits. Only the class's own file is fingerprinted, not what
    it imports."""
    sources: dict[str, str] = {}
    pending = [learner]
    while pending:
        item = pending.pop()
        cls = type(item)
        if cls.__module__.partition(".")[0] != "juggler":
            digest = cls.__dict__.get("__juggler_source_sha256__")
            if digest is None:  # built by hand, not by name: its module's file, if it has one
                digest = _file_sha256(getattr(sys.modules.get(cls.__module__), "__file__",
                                              None))
            if digest is not None:
                sources[learner_spec(item)] = digest
        get_params = getattr(item, "get_params", None)
        if callable(get_params):
            pending += [v for v in get_params().values() if isinstance(v, Learner)]
    return sources or None


def _check_signatures(spec: str, cls: type) -> None:
    """Refuse a class whose methods cannot be called as juggler calls them (``CALLED_AS``)."""
    for method, arguments in CALLED_AS.items():
        member = inspect.getattr_static(cls, method)
        if isinstance(member, staticmethod | classmethod) or not inspect.isfunction(member):
            continue  # not a plain method: called as it is, unchecked
        try:
            signature = inspect.signature(member)
            signature.bind(*([None] * (len(arguments) + 1)))  # self and the arguments
        except TypeError:
            raise LearnerSpecError(
                f"Learner {spec!r}: {cls.__name__}.{method}{signature} cannot be called as "
                f"{method}({', '.join(arguments)}), as juggler calls it.") from None
        except ValueError:  # no signature to be had (a builtin): called as it is
            continue


def _check_copyable(spec: str, learner: Any) -> None:
    """Refuse a learner that cannot be copied or sent to a worker process: every run starts
    from a copy of it, and ``--jobs`` and Dask send it by cloudpickle."""
    try:
        copy.deepcopy(learner)
        for cloudpickle in _cloudpickles()[:1]:
            cloudpickle.dumps(learner)
    except Exception as exc:
        raise LearnerSpecError(
            f"Learner {spec!r} cannot be copied ({type(exc).__name__}: {exc}): every run "
            "starts from a copy of it and --jobs sends it to other processes, so it may keep "
            "no locks, open files, generators or other such handles.") from None


def _import_learner_module(where: str, spec: str):
    if where.endswith(".py"):
        path = Path(where)
        if not path.is_file():
            raise LearnerSpecError(f"Learner {spec!r}: no file {where}.")
        name = f"_juggler_user_learner_{path.stem}"
        loader_spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(loader_spec)
        sys.modules[name] = module  # dataclasses and pickling look the module up by name
        try:
            loader_spec.loader.exec_module(module)
        except Exception as exc:
            raise LearnerSpecError(f"Learner {spec!r}: importing {where} failed: "
                                   f"{type(exc).__name__}: {exc}") from exc
        _pickle_by_value(module)
        _remember_user_file(module, spec)
        return module
    if str(Path.cwd()) not in sys.path and "" not in sys.path:
        sys.path.insert(0, str(Path.cwd()))  # a module beside the user, as `python -m` would
    try:
        module = importlib.import_module(where)
    except Exception as exc:
        hint = (" (run juggler from the folder that holds it, or put that folder on "
                "PYTHONPATH)" if isinstance(exc, ModuleNotFoundError)
                and exc.name == where.partition(".")[0] else "")
        raise LearnerSpecError(f"Learner {spec!r}: cannot import {where}: "
                               f"{type(exc).__name__}: {exc}{hint}") from exc
    if module.__name__.partition(".")[0] != "juggler":
        _pickle_by_value(module)
        _remember_user_file(module, spec)
    return module


def _remember_user_file(module, spec: str) -> None:
    filename = getattr(module, "__file__", None) or ""
    USER_LEARNERS[module.__name__] = (str(Path(filename).resolve()) if filename else "", spec)


def note_user_code(exc: BaseException) -> None:
    """In a worker process: if ``exc`` passed through a user learner's code, add a note naming
    its module (the note travels back with the exception; the code's frames do not say).

    cloudpickle sends a user learner's code by value, and its frames are named
    ``<dynamic-code>`` in the worker; only user learners are sent that way.
    """
    tb = exc.__traceback__
    while tb is not None:
        if tb.tb_frame.f_code.co_filename == "<dynamic-code>":
            exc.add_note(USER_CODE_NOTE + str(tb.tb_frame.f_globals.get("__name__")))
            return
        tb = tb.tb_next


def learner_fault(exc: BaseException) -> str | None:
    """If ``exc`` was raised in a user learner's own code, a message that says which learner
    failed and how, with the traceback from its first frame in the user's code (juggler's
    frames above it are left out: they are the same for every learner); else None.

    From a worker process, the learner is named by :func:`note_user_code`'s note, and the
    traceback is the worker's: joblib sends it as text in the exception's ``__cause__``, Dask
    as frames of ``<dynamic-code>``.
    """
    notes = [note for note in getattr(exc, "__notes__", ()) if note.startswith(USER_CODE_NOTE)]
    frames = traceback.extract_tb(exc.__traceback__)
    if not notes:
        by_file = {filename: spec for filename, spec in USER_LEARNERS.values() if filename}
        for index, frame in enumerate(frames):
            spec = by_file.get(str(Path(frame.filename).resolve()))
            if spec is not None:
                where = "".join(traceback.format_list(frames[index:])).rstrip()
                return (f"learner {spec!r} raised {type(exc).__name__}: {exc}\n"
                        f"Traceback from the learner (most recent call last):\n{where}")
        return None
    module = notes[0][len(USER_CODE_NOTE):]
    spec = USER_LEARNERS.get(module, ("", module))[1]
    remote = str(exc.__cause__).strip().strip('"').splitlines() if exc.__cause__ else []
    first = next((i for i, line in enumerate(remote) if 'File "<dynamic-code>"' in line), None)
    if first is not None:  # joblib's text
        where = "\n".join(remote[first:]).rstrip()
    else:  # Dask's frames
        first = next((i for i, frame in enumerate(frames)
                      if frame.filename == "<dynamic-code>"), len(frames))
        where = "".join(traceback.format_list(frames[first:])).rstrip()
    return (f"learner {spec!r} raised {type(exc).__name__}: {exc}\n"
            f"Traceback from the learner, in a worker process:\n{where}")


def _pickle_by_value(module) -> None:
    """Let a user's learner travel to worker processes and cluster nodes that cannot import
    its module (a file beside the user): cloudpickle, which joblib's workers and Dask use,
    then sends the class itself rather than a reference to it."""
    for cloudpickle in _cloudpickles():
        if module.__name__ not in cloudpickle.list_registry_pickle_by_value():
            cloudpickle.register_pickle_by_value(module)


def _cloudpickles() -> list:
    """The cloudpickles installed: joblib's own copy (its workers') and the package (Dask's)."""
    found = []
    for name in ("joblib.externals.cloudpickle", "cloudpickle"):
        try:
            found.append(importlib.import_module(name))
        except ImportError:
            continue
    return found


def make_learner(spec: str, **params: Any) -> Learner:
    """Build the learner named by ``spec`` with constructor parameters ``params``.

    Raises
    ------
    LearnerSpecError
        If ``spec`` names no learner (the message lists the valid names), or a parameter is
        one the learner does not take (the message lists those it takes) or has a bad value.
    """
    cls = learner_class(spec)
    signature = inspect.signature(cls.__init__).parameters
    variadic = (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD)
    accepted = [name for name, p in signature.items()
                if name != "self" and p.kind not in variadic]
    takes_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in signature.values())
    unknown = [] if takes_any else sorted(set(params) - set(accepted))
    if unknown:
        raise LearnerSpecError(
            f"Learner {spec!r} ({cls.__name__}) takes no parameter {', '.join(unknown)}. "
            f"It takes: {', '.join(accepted) or 'no parameters'}."
        )
    # A learner's learner parameters (``by_hit_index``'s first, rest) may be given by name.
    params = {key: (_nested_learner(spec, key, value) if isinstance(value, str) and key in
                    signature and "Learner" in str(signature[key].annotation) else value)
              for key, value in params.items()}
    try:
        learner = cls(**params)
        # Every run records its learner's parameters: a learner that cannot give them is
        # refused now, not after its runs (get_params names the parameter it does not keep;
        # a class of the user's without get_params is recorded without parameters).
        kept = (get_params() if callable(get_params := getattr(learner, "get_params", None))
                else None)
    except (TypeError, ValueError, ImportError) as exc:  # ImportError: an extra is missing
        raise LearnerSpecError(f"Learner {spec!r}: {exc}") from exc
    lost = sorted(set(params) - set(kept)) if takes_any and kept is not None else []
    if lost:
        # A stored session is rebuilt from get_params(): without them, evaluate and --resume
        # would make another learner than the one that practised.
        raise LearnerSpecError(
            f"Learner {spec!r} takes {', '.join(lost)} through **{_var_keyword(signature)} "
            "but its get_params() does not return them, so no run could record them: take "
            "each as a named constructor parameter, or override get_params().")
    _check_copyable(spec, learner)
    return learner


def _var_keyword(signature) -> str:
    return next(name for name, p in signature.items() if p.kind is inspect.Parameter.VAR_KEYWORD)


def _nested_learner(spec: str, key: str, value: str) -> Learner:
    """The learner named by parameter ``key`` of learner ``spec`` (``--param first=constant``);
    a bad name is reported as that parameter's."""
    try:
        return make_learner(value)
    except LearnerSpecError as exc:
        raise LearnerSpecError(f"Learner {spec!r}, parameter {key}: {exc}") from exc


def parse_params(items: Iterable[str]) -> dict[str, Any]:
    """``["k=5", "rate=0.3", "first=constant"]`` -> ``{"k": 5, "rate": 0.3, "first": ...}``.

    A value is read as a TOML value (``5``, ``0.3``, ``true``, ``[0.1, 0, 0]``, ``"text"``);
    a bare word that is not TOML (``constant``) is taken as a string, but a Python spelling
    (``False``, ``.5``, ``(0.1, 0, 0)``: ``PYTHON_SPELLINGS``) is refused, naming TOML's.
    """
    params: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key.isidentifier():
            raise LearnerSpecError(f"--param {item!r}: expected KEY=VALUE, e.g. "
                                   "--param min_records=10")
        if key in params:
            raise LearnerSpecError(f"--param {key} given twice")
        try:
            params[key] = tomllib.loads(f"value = {text.strip()}")["value"]
        except tomllib.TOMLDecodeError:
            if PYTHON_SPELLINGS.fullmatch(text.strip()):
                raise LearnerSpecError(
                    f"--param {item!r}: not a TOML value (write booleans as true or false, "
                    "numbers as 0.5 or 5.0, vectors as [0.1, 0, 0], text in quotes; leave a "
                    "parameter out for its default)") from None
            params[key] = text.strip()
    return params


def learner_catalogue() -> list[dict[str, Any]]:
    """Every registered learner for ``juggler learners [--json]``, in registry order
    (:func:`learner_entry` of each)."""
    return [learner_entry(name) for name in LEARNERS]


def learner_entry(spec: str) -> dict[str, Any]:
    """What ``juggler learners NAME`` says of the learner ``spec`` (a registered name, or a
    user's ``module:Class`` or ``file.py:Class``).

    Returns
    -------
    dict
        ``{"name", "class" (module:Class), "parameters" ({name: default}, JSON-plain; None
        for a parameter without a default), "parameter_help" ({name: its meaning, unit and
        valid values}, from the class docstring's numpydoc ``Parameters`` section),
        "summary" (the class docstring's first line), "source"}``.

    Raises
    ------
    LearnerSpecError
        As :func:`learner_class`.
    """
    cls = learner_class(spec)
    signature = inspect.signature(cls.__init__)
    parameters = {
        key: (None if p.default is inspect.Parameter.empty else _plain(p.default))
        for key, p in signature.parameters.items()
        if key != "self" and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)}
    # The class's own docstring: inspect.getdoc would give an undocumented user class the
    # base class's ("A task-level learner: ..."), as if it described that class.
    doc = inspect.cleandoc(cls.__dict__.get("__doc__") or "")
    documented = parameter_help(doc)
    where = cls.__dict__.get("__juggler_spec__", f"{cls.__module__}:{cls.__qualname__}")
    return {"name": spec, "class": where,
            "parameters": parameters,
            "parameter_help": {key: documented.get(key, "") for key in parameters},
            "summary": doc.strip().splitlines()[0] if doc.strip() else "",
            "source": SOURCES.get(spec, "yours" if spec not in LEARNERS else "")}


def parameter_help(doc: str) -> dict[str, str]:
    """``{name: text}`` from a numpydoc docstring's ``Parameters`` section: each entry's name
    line (``name`` or ``name : type``) and its indented description, joined into one line."""
    lines = doc.splitlines()
    try:
        start = next(i for i in range(len(lines) - 1) if lines[i].strip() == "Parameters"
                     and set(lines[i + 1].strip()) == {"-"}) + 2
    except StopIteration:
        return {}
    entries: dict[str, list[str]] = {}
    current: list[str] | None = None
    for i in range(start, len(lines)):
        line = lines[i]
        if i + 1 < len(lines) and line.strip() and set(lines[i + 1].strip()) == {"-"}:
            break  # the next section's header
        if line and not line[0].isspace():
            current = entries.setdefault(line.split(":")[0].strip(), [])
        elif current is not None and line.strip():
            current.append(line.strip())
    return {name: " ".join(text) for name, text in entries.items()}


def learner_spec(learner: Any) -> str:
    """The spec that names ``learner``'s class: its registered name, else module:Class."""
    cls = type(learner)
    if LEARNERS.get(getattr(cls, "name", None)) is cls:
        return cls.name
    if "__juggler_spec__" in cls.__dict__:  # loaded from a file (learner_class)
        return cls.__dict__["__juggler_spec__"]
    module = sys.modules.get(cls.__module__)
    file = getattr(module, "__file__", None)
    if cls.__module__.startswith("_juggler_user_learner_") and file:
        return f"{file}:{cls.__qualname__}"
    return f"{cls.__module__}:{cls.__qualname__}"


def describe_learner(learner: Any) -> dict[str, Any]:
    """``{"learner": spec, "params": {...}}`` in plain JSON types; learners inside a learner's
    parameters (``ByHitIndex``) are described the same way."""
    get_params = getattr(learner, "get_params", None)
    params = get_params() if callable(get_params) else {}
    return {"learner": learner_spec(learner),
            "params": {key: _plain(value) for key, value in params.items()}}


def learner_from_description(description: dict[str, Any]) -> Learner:
    """Rebuild a (fresh, unfitted) learner from :func:`describe_learner`'s output.

    Raises
    ------
    LearnerSpecError
        If ``description`` is not such an output (``{"learner": name, "params": {...}}``), or
        :func:`make_learner` refuses it.
    """
    if not (_is_description(description) and isinstance(description["params"], dict)):
        raise LearnerSpecError(f"A learner description is {{'learner': name, 'params': "
                               f"{{...}}}}, as describe_learner gives; got {description!r}.")
    params = {key: (learner_from_description(value) if _is_description(value) else value)
              for key, value in description["params"].items()}
    return make_learner(description["learner"], **params)


def _is_description(value: Any) -> bool:
    return isinstance(value, dict) and set(value) == {"learner", "params"}


def _plain(value: Any) -> Any:
    if all(hasattr(value, member) for member in CONTRACT) and not isinstance(value, type):
        return describe_learner(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if value is None or isinstance(value, bool | int | float | str):
        return value
    raise LearnerSpecError(f"learner parameter value {value!r} ({type(value).__name__}) "
                           "cannot be stored: use numbers, strings, lists or learners")
