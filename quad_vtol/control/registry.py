"""Which controller flies: the built-in kinds and user controllers by path.

``[controller] kind`` names a built-in (:data:`BUILTIN`) or ``"python"``, whose ``path`` is
``"file.py:Class"`` (a file, relative to the scenario's folder) or ``"package.module:Class"``.
A user class is built as ``Class(params, model)`` with the scenario's [controller] table and
the :class:`~quad_vtol.control.design.DesignModel` of the vehicle it is designed for (or
through its own ``from_params(params, **physical_values)`` when it has one), and must have
``initial_state(obs, ref)`` and ``step(t, state, obs, ref) -> (ControlOutput, state)``
(:class:`~quad_vtol.control.protocol.Controller`). It is batchable when it also has
``batch_key``, ``stacked`` and ``take``; otherwise sweeps fly it member by member.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import inspect
import re
from pathlib import Path
from typing import Any

from quad_vtol.control.design import DesignModel
from quad_vtol.control.protocol import BatchableController, Controller
from quad_vtol.errors import ScenarioError
from quad_vtol.scenario.params import ControllerParams
from quad_vtol.scenario.user_code import load_object, user_file

#: kind -> "module:Class" of the built-in controllers.
BUILTIN = {
    "intsm": "quad_vtol.control.controller:PaperController",
    "ntsm": "quad_vtol.control.ntsm:NtsmController",
    "smc": "quad_vtol.control.smc:SmcController",
    "pid": "quad_vtol.control.pid:PidController",
    "se3": "quad_vtol.control.se3:Se3Controller",
}

#: The methods a controller needs, with the arguments they take after ``self``.
REQUIRED = {"initial_state": ("obs", "ref"), "step": ("t", "state", "obs", "ref")}


#: A user controller's ``kind``: it names the log topic ``/quad/controller/<kind>`` and the
#: scorecard's rows.
KIND_PATTERN = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*")


def _fail(problem: str) -> ScenarioError:
    return ScenarioError("", "controller.path", problem)


def declared_kind(cls: type) -> Any:
    """The kind a controller class declares; without one, its name in lower case."""
    return getattr(cls, "kind", cls.__name__.lower())


def _check_declarations(cls: type, path: str) -> None:
    """A user class's ``kind``, where it declares one, is of KIND_PATTERN, and its
    ``internal_names`` a tuple (that they are field names the log can hold is checked where
    the log's schemas are known: :func:`quad_vtol.sim.flight.check_controller`)."""
    name = cls.__name__
    kind = declared_kind(cls)
    if not isinstance(kind, str) or not KIND_PATTERN.fullmatch(kind):
        raise _fail(f"{path}: {name}.kind must be a name of letters, digits, '_', '.' and "
                    f"'-', found {kind!r}")
    names = getattr(cls, "internal_names", ())
    if isinstance(names, str) or not isinstance(names, (tuple, list)):
        raise _fail(f"{path}: {name}.internal_names must be a tuple of names, found {names!r}")


def _signature(fn: Any) -> inspect.Signature | None:
    """``fn``'s signature, or None where Python cannot tell (a builtin): then unchecked."""
    try:
        return inspect.signature(fn)
    except (TypeError, ValueError):
        return None


def _takes(signature: inspect.Signature, cls: type, method: str, n: int) -> bool:
    """Whether ``cls``'s ``method`` of that signature (as looked up on the class) can be
    called on an instance with ``n`` arguments by position, as the loop calls it: a plain
    function is given the instance first; a staticmethod, a classmethod or a callable object
    is not. Defaults, ``*args`` and ``**kwargs`` are fine (a wrapping decorator)."""
    needs_self = inspect.isfunction(inspect.getattr_static(cls, method, None))
    try:
        signature.bind(*range(n + needs_self))
    except TypeError:
        return False
    return True


def load_class(path: str) -> type:
    """The class named by ``"file.py:Class"`` or ``"package.module:Class"``; ScenarioError
    (one line, naming controller.path) for a missing file, an import error or a missing
    class (the loader shared with user references: :func:`~quad_vtol.scenario.user_code.
    load_object`)."""
    module_name, _, class_name = path.rpartition(":")
    cls = load_object(path, "controller.path", "Class")
    if not isinstance(cls, type):
        raise _fail(f"{path}: {module_name} has no class {class_name!r}")
    for method, args in REQUIRED.items():
        fn = getattr(cls, method, None)
        if not callable(fn):
            raise _fail(f"{path}: {class_name} has no method {method}{args}")
        signature = _signature(fn)
        if signature is not None and not _takes(signature, cls, method, len(args)):
            raise _fail(f"{path}: {class_name}.{method} must take ({', '.join(args)}) by "
                        f"position, its signature is {signature}")
    _check_declarations(cls, path)
    return cls


def controller_class(params: ControllerParams) -> type:
    """The class that flies ``params.kind``."""
    if params.kind == "python":
        return load_class(params.path)
    module, _, name = BUILTIN[params.kind].partition(":")
    return getattr(importlib.import_module(module), name)


def build_controller(params: ControllerParams, **physical: Any) -> Controller:
    """The controller of ``params`` designed on a vehicle's physical values (``mass``,
    ``inertia``, ``translational_drag``, ``angular_damping``, ``gravity``)."""
    cls = controller_class(params)
    if params.kind != "python":
        return cls.from_params(params, **physical)
    built = ".from_params(params, ...)" if hasattr(cls, "from_params") else "(params, model)"
    try:
        controller = (cls.from_params(params, **physical) if hasattr(cls, "from_params")
                      else cls(params, DesignModel.of(**physical)))
    except (Exception, SystemExit) as exc:     # a user's sys.exit is its constructor failing
        raise _fail(f"{params.path}: {cls.__name__}{built} failed: "
                    f"{type(exc).__name__}: {exc}") from None
    if not hasattr(controller, "kind"):
        try:
            controller.kind = declared_kind(cls)
        except AttributeError:
            raise _fail(f"{params.path}: {cls.__name__} has no kind and takes none (its "
                        f"__slots__): declare kind = \"...\" in the class") from None
    return controller


def batchable(controller: Any) -> bool:
    """Whether ``controller`` can fly a batch (its numbers stack)."""
    return isinstance(controller, BatchableController)


def provenance(params: ControllerParams) -> dict[str, str]:
    """What identifies the controller that flew: its kind, and for a user controller its path
    and the SHA-256 of its file."""
    out = {"kind": params.kind}
    if params.kind == "python":
        out["path"] = params.path
        file = user_file(params.path) or _module_file(params.path.rpartition(":")[0])
        if file is not None and file.is_file():
            out["sha256"] = hashlib.sha256(file.read_bytes()).hexdigest()
    return out


def _module_file(module: str) -> Path | None:
    """The source file of an importable module (None where it has none or cannot be found)."""
    try:
        spec = importlib.util.find_spec(module)
    except (ImportError, ValueError):
        return None
    return Path(spec.origin) if spec is not None and spec.has_location else None
