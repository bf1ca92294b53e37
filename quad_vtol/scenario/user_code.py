"""User code named in a scenario by path: ``"file.py:name"`` or ``"package.module:name"``.

A file path is relative to the scenario file's folder (resolved when the scenario is
loaded, :func:`quad_vtol.scenario.params.load_scenario`), and its folder is at the front of
``sys.path`` while it is imported, as for ``python file.py``, so that its own imports of
modules beside it work; a module path is imported from ``sys.path`` (an installed package,
or ``PYTHONPATH``). Every failure is a one-line :class:`ScenarioError` naming the scenario key
that gave the path (``controller.path``, ``reference.path``), so the CLI exits 2.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib
import importlib.util
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from quad_vtol.errors import ScenarioError
from quad_vtol.paths import missing_input


def user_file(path: str) -> Path | None:
    """The file of a ``"file.py:name"`` path (None for ``"package.module:name"``)."""
    module = path.rpartition(":")[0]
    return Path(module) if module.endswith(".py") else None


def load_object(path: str, key: str, what: str = "name") -> Any:
    """The object named by ``"file.py:name"`` or ``"package.module:name"``.

    Args:
        path: the path as the scenario gives it (a file path already resolved against the
            scenario's folder).
        key: the dotted scenario key that gave it, named in every error.
        what: what the name is, for the messages ("Class", "function").

    Returns:
        The module's attribute ``name`` (a file is imported once per resolved path, as
        module ``quad_vtol_user_<hash>``).

    Raises:
        ScenarioError: (one line, naming ``key``) for a malformed path, a missing file, an
            import error or a missing name.
    """
    module_name, _, name = path.rpartition(":")
    if not module_name or not name:
        raise ScenarioError("", key, f"expected \"file.py:{what}\" or \"package.module:{what}\""
                                     f", found {path!r}")
    file = user_file(path)
    if file is None and not all(part.isidentifier() for part in module_name.split(".")):
        raise ScenarioError("", key, f"expected \"file.py:{what}\" or \"package.module:{what}\""
                                     f", found {path!r} (a module path is dotted names)")
    try:
        if file is not None:
            if not file.is_file():
                raise ScenarioError("", key, f"{file}: {missing_input(file)} (a relative "
                                    "path is taken from the scenario file's folder)")
            unique = hashlib.sha1(str(file.resolve()).encode()).hexdigest()[:8]
            module_id = f"quad_vtol_user_{unique}"
            if module_id in sys.modules:               # imported before in this process
                return _attribute(sys.modules[module_id], path, name, key, what)
            spec = importlib.util.spec_from_file_location(module_id, file)
            if spec is None or spec.loader is None:
                raise ScenarioError("", key, f"{file}: not a Python file")
            module = importlib.util.module_from_spec(spec)
            sys.modules[module_id] = module
            try:
                with _on_sys_path(file.resolve().parent), _own_modules(file.resolve().parent,
                                                                      module_id):
                    spec.loader.exec_module(module)
            except BaseException:
                del sys.modules[module_id]             # never a half-imported module
                raise
        else:
            module = importlib.import_module(module_name)
    except ScenarioError:
        raise
    except (Exception, SystemExit) as exc:
        # the user's code failed to import (or called sys.exit there): say how, in one line
        hint = ""
        if file is None and isinstance(exc, ModuleNotFoundError) and exc.name and \
                module_name.split(".")[0] == exc.name.split(".")[0]:
            hint = (" (a module path is imported from sys.path: install the package or set "
                    "PYTHONPATH; a file beside the scenario is \"file.py:" + what + "\")")
        raise ScenarioError("", key, f"{path}: cannot import: {type(exc).__name__}: "
                                     f"{exc}{hint}") from None
    return _attribute(module, path, name, key, what)


@contextlib.contextmanager
def _own_modules(folder: Path, keep: str) -> Iterator[None]:
    """Modules the block imports from ``folder`` (a user file's ``import helper`` of a file
    beside it) are taken out of ``sys.modules`` after it, the importing module (``keep``)
    aside: the file holds them by reference, and another user file's ``helper`` from
    another folder is then its own, not this one's cached under the same name."""
    before = set(sys.modules)
    try:
        yield
    finally:
        for name in set(sys.modules) - before - {keep}:
            origin = getattr(sys.modules.get(name), "__file__", None)
            if origin is not None and Path(origin).resolve().is_relative_to(folder):
                sys.modules.pop(name, None)


@contextlib.contextmanager
def _on_sys_path(folder: Path) -> Iterator[None]:
    """``folder`` first on ``sys.path`` while the block runs (unless it is there already)."""
    entry = str(folder)
    if entry in sys.path:
        yield
        return
    sys.path.insert(0, entry)
    try:
        yield
    finally:
        with contextlib.suppress(ValueError):
            sys.path.remove(entry)


def _attribute(module: Any, path: str, name: str, key: str, what: str) -> Any:
    """``module.name``; ScenarioError naming ``key`` when it has none."""
    if not hasattr(module, name):
        raise ScenarioError("", key, f"{path}: {path.rpartition(':')[0]} has no "
                                     f"{what.lower()} {name!r}")
    return getattr(module, name)
