"""A string field that takes one of a table's names, where the table can grow at start-up.

The output formats are such a table: proto holds the v1 formats, and the gateway's format
registry (gateway/formats.py) adds any format it registers, so a request may name exactly
the formats the gateway serves. Validation and the JSON schema read the table when they run
(a `Literal` would freeze it at import): for the built-in names both are what a `Literal`
gives, the same error (`literal_error`, "Input should be 'a', 'b' or 'c'") and the same
schema (`{"enum": [...], "type": "string"}`).
"""

from __future__ import annotations

from collections.abc import Collection

from pydantic import GetCoreSchemaHandler, GetJsonSchemaHandler
from pydantic.json_schema import JsonSchemaValue
from pydantic_core import PydanticCustomError, core_schema


class OneOfNames:
    """Annotated[str, OneOfNames(table)]: the value must be one of `table`'s names (live)."""

    def __init__(self, names: Collection[str]) -> None:
        self.names = names  # kept by reference: names added later are accepted

    def _check(self, value: object) -> str:
        if isinstance(value, str) and value in self.names:
            return value
        names = [repr(n) for n in self.names]
        expected = names[0] if len(names) == 1 else f"{', '.join(names[:-1])} or {names[-1]}"
        raise PydanticCustomError("literal_error", "Input should be {expected}", {"expected": expected})

    def __get_pydantic_core_schema__(self, source: object, handler: GetCoreSchemaHandler) -> core_schema.CoreSchema:
        return core_schema.no_info_plain_validator_function(self._check)

    def __get_pydantic_json_schema__(
        self, schema: core_schema.CoreSchema, handler: GetJsonSchemaHandler
    ) -> JsonSchemaValue:
        return {"enum": list(self.names), "type": "string"}
