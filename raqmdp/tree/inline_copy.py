"""A compile-time fix for numba's IR inlining: copy a callee's blocks with one memo.

The kernels inline their helpers at numba IR level (`inline="always"`), nested several
deep (search_k <- expand_k <- rollout_k <- step_k ...). For every call site numba's
`InlineWorker.inline_ir` copies the callee's IR block by block, each block with its own
`copy.deepcopy`. Every variable of a block refers to the function's one `Scope`, which
holds every variable of the function, so each block's copy copies the whole scope again:
for a callee that has itself inlined others the cost grows as blocks x variables. With
this project's kernels that was 16M deep-copied objects and about 13 of a cold first
decision's 19 s (cProfile, 2026-12-24). Upstream: numba issue 8989 ("Spurious deep copies
in inlining", open); numba PR 9245 made the copy of one `Var` cheaper, not this.

`apply()` replaces `inline_ir` with numba's own source, changed in one place: the blocks
are copied with one shared memo, so the scope is copied once per call site and all the
copied blocks refer to that one copy, as all the original blocks refer to one scope. The
statements, variables and their names are the same, so the typed IR and the machine code
are too (tests/tree/test_inline_copy.py compares kernels compiled both ways). If the
installed numba's source does not have the expected lines, nothing is changed (the
compile is slower, never different). Applied when the first kernel of a process is
compiled (`raqmdp.tree.jit`), never at import.
"""

from __future__ import annotations

import inspect
import textwrap
import threading

_PER_BLOCK = """
        for block_label, block in the_ir.blocks.items():
            new_block = copy.deepcopy(the_ir.blocks[block_label])
"""
_ONE_MEMO = """
        memo = {}  # raqmdp.tree.inline_copy: the blocks' one scope, copied once
        for block_label, block in the_ir.blocks.items():
            new_block = copy.deepcopy(the_ir.blocks[block_label], memo)
"""
_lock = threading.Lock()
_state: dict = {}  # "applied": True (patched) or False (numba's source not as expected)


def patched_source(source: str) -> str | None:
    """`inline_ir`'s source with the one-memo copy, or None if it lacks the expected lines."""
    source = textwrap.dedent(source)
    if source.count(_PER_BLOCK) != 1:
        return None
    return source.replace(_PER_BLOCK, _ONE_MEMO)


def apply() -> bool:
    """Patch numba's `InlineWorker.inline_ir` once per process; True if it is patched."""
    with _lock:
        if "applied" not in _state:
            from numba.core import inline_closurecall as icc

            original = icc.InlineWorker.inline_ir
            source = patched_source(inspect.getsource(original))
            if source is None:
                _state["applied"] = False
            else:
                namespace = dict(vars(icc))  # the function's globals, as in numba
                exec(compile(source, icc.__file__, "exec"), namespace)
                patched = namespace["inline_ir"]
                patched.__wrapped__ = original
                setattr(icc.InlineWorker, "inline_ir", patched)
                _state["applied"] = True
        return _state["applied"]
