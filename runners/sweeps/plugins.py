"""What `--planner package.module:Name` may name: a planner plug-in, checked before it is
called (docs/planner_plugins.md).

A plug-in is either a class with a `decide` method, or a function marked as a factory
with the attribute `raqmdp_planner_factory = True`. Nothing else is accepted: `os:system`,
`os:getcwd`, `subprocess:Popen` (a class without `decide`) or `builtins:print` are refused
with one line and never called. The check reads attributes only (`inspect.getattr_static`
runs no descriptor or `__getattr__` of the plug-in); the module is imported, so its top
level runs, as for any module one names.
"""

from __future__ import annotations

import inspect

FACTORY_MARK = "raqmdp_planner_factory"
WHAT = (
    "a class with a decide(belief) method, or a function marked "
    f"{FACTORY_MARK} = True (docs/planner_plugins.md)"
)


def plugin_problem(target: object) -> str | None:
    """Why `target` is not a planner plug-in, or None if it is one."""
    if inspect.isclass(target):
        decide = inspect.getattr_static(target, "decide", None)
        if decide is None:
            return "is a class without a decide method"
        if not (inspect.isfunction(decide) or isinstance(decide, (staticmethod, classmethod))):
            return "is a class whose decide is not a method"
        return None
    if inspect.isfunction(target):
        try:
            marked = inspect.getattr_static(target, FACTORY_MARK, False) is True
        except Exception:
            marked = False
        return None if marked else f"is a function not marked {FACTORY_MARK} = True"
    return f"is a {type(target).__name__}, not a class or a marked factory"
