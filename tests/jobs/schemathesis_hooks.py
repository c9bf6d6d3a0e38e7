"""Loaded by schemathesis (SCHEMATHESIS_HOOKS) in tests/jobs/test_schemathesis.py: one fix to
schemathesis 4.32.5's negative generation, the newest release on the package index.

A negative mutation of an array whose items are a union (a scene's `obstacles`: a circle or a
polygon, in POST /v1/generate and POST /v1/jobs) can demand an element outside the union while
keeping `items: <the union>`, a schema no array meets. schemathesis means to answer such a
contradiction with no values, so that it draws another mutation (`_repeated`: "nothing meets
the demand, so no array clears the schema this way"), but inside a recursive schema it skips
that test, and Hypothesis's own check then raises InvalidSchema "Cannot generate an array with
1 demanded elements". That error ends the phase that meets it (the stateful phase, here), so
the run made 912 requests of its 1,000 when it came early. Here the empty demand gives no
values, as schemathesis intends; every other InvalidSchema is raised as before.
"""

from __future__ import annotations

from typing import Any

from hypothesis import strategies as st
from schemathesis.core.errors import InvalidSchema
from schemathesis.generation.jsonschema import strategy as _strategy

_repeated = _strategy._repeated


def _repeated_or_nothing(placement: Any, ctx: Any, *, unique: bool) -> Any:
    try:
        return _repeated(placement, ctx, unique=unique)
    except InvalidSchema as exc:
        if "has no values" in str(exc.__cause__):  # the demanded element's strategy is empty
            return st.nothing()
        raise


_strategy._repeated = _repeated_or_nothing
