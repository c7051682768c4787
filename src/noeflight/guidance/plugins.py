"""Guidance laws named by import path ("package.module:ClassName"): finding and checking one.

Below the laws themselves (tests/test_layers.py's "parameters" layer): the scenario checks a
plug-in law's ``[guidance.params]`` against the law's own ``Params`` dataclass when the file
loads (``scenario.schema``), which must not load the guidance laws to do it. The law is built
by ``guidance.make_guidance`` (the one place).
"""

from __future__ import annotations

import dataclasses
import importlib

from noeflight.guidance.params import KNOWN_LAWS, is_law_path
from noeflight.protocols import GuidanceLaw


class LawError(ValueError):
    """A ``guidance.law`` import path that names no usable law (one line: what is wrong)."""


def plugin_law(law: str) -> type:
    """The class a user's law ``"package.module:ClassName"`` names, checked: the module
    imports, the class is there, it has the methods of ``noeflight.protocols.GuidanceLaw``,
    and its ``Params`` (when it declares one) is a frozen dataclass. Raises ``LawError``."""
    if not is_law_path(law):
        raise LawError(
            f"must be one of {', '.join(map(repr, KNOWN_LAWS))} or an import path "
            f"'package.module:ClassName' (got {law!r})"
        )
    module_name, _, class_name = law.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name is not None and (module_name + ".").startswith(exc.name + "."):
            raise LawError(
                f"cannot import {module_name!r} ({exc}): is its folder on PYTHONPATH?"
            ) from None
        raise LawError(f"importing {module_name!r} failed: {type(exc).__name__}: {exc}") from None
    except Exception as exc:  # the user's module is broken: say how, in one line
        why = str(exc).splitlines()[0] if str(exc) else ""
        raise LawError(f"importing {module_name!r} failed: {type(exc).__name__}: {why}") from None
    cls = getattr(module, class_name, None)
    if cls is None:
        raise LawError(f"module {module_name!r} has no {class_name!r}")
    if not isinstance(cls, type) or not issubclass(cls, GuidanceLaw):
        raise LawError(
            f"{law!r} is not a guidance law: a class with reset() and "
            "update(p_W, v_W, psi_rad, database) (noeflight.protocols.GuidanceLaw)"
        )
    own = getattr(cls, "Params", None)
    frozen = getattr(getattr(own, "__dataclass_params__", None), "frozen", False)
    if own is not None and not (isinstance(own, type) and dataclasses.is_dataclass(own) and frozen):
        raise LawError(f"{law}.Params must be a frozen dataclass (@dataclass(frozen=True))")
    return cls


def law_params_class(law: str) -> type | None:
    """The parameter dataclass of law ``law`` (the class's ``Params``), None for the built-in
    laws (whose parameters are the [guidance] table) and for a class that declares none."""
    if law in KNOWN_LAWS:
        return None
    return getattr(plugin_law(law), "Params", None)


__all__ = ["LawError", "law_params_class", "plugin_law"]
