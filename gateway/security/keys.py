"""API keys: read from the environment or a file, kept only as sha256 hashes.

A configured entry is `[name=]sha256:<64 hex digits>` (the form to store) or `[name=]<raw key>`
(hashed as soon as it is read; the raw key is not kept). A presented key is hashed and looked
up; API keys are long random strings (`storymotion_` + 32 url-safe bytes from
`new_api_key()`), so an unsalted sha256 is enough: there is nothing to brute-force.
A key's `key_id` (first 16 hex digits of its hash) names its jobs and limits in Redis.
"""

from __future__ import annotations

import hashlib
import hmac
import logging
import re
import secrets
from dataclasses import dataclass
from pathlib import Path

from runtime import localnet

log = logging.getLogger("storymotion.gateway.security")

_HASHED = re.compile(r"^sha256:([0-9a-fA-F]{64})$")
OPEN_KEY_ID = "open"  # the one principal of a gateway running without keys (loopback only)


def hash_key(raw: str) -> str:
    """sha256 hex digest of a raw key."""
    return hashlib.sha256(raw.encode()).hexdigest()


def new_api_key() -> str:
    return "storymotion_" + secrets.token_urlsafe(32)


@dataclass(frozen=True)
class Principal:
    """Who is calling: the key's id (Redis names) and its configured name (logs)."""

    key_id: str
    name: str


class KeyRing:
    def __init__(self, hashes: dict[str, str]) -> None:
        """hashes: sha256 hex -> name."""
        self._by_hash = {h.lower(): n for h, n in hashes.items()}

    @property
    def empty(self) -> bool:
        return not self._by_hash

    def __len__(self) -> int:
        return len(self._by_hash)

    def lookup(self, raw: str | None) -> Principal | None:
        if not raw:
            return None
        digest = hash_key(raw)
        name = None
        for h, n in self._by_hash.items():  # constant time per entry; a handful of keys
            if hmac.compare_digest(h, digest):
                name = n
        return Principal(key_id=digest[:16], name=name) if name is not None else None

    @classmethod
    def parse(cls, text: str, source: str) -> KeyRing:
        hashes: dict[str, str] = {}
        entries = [e for line in text.splitlines() for e in line.split("#", 1)[0].split(",")]
        for lineno, raw_entry in enumerate(entries, start=1):
            entry = raw_entry.strip()
            if not entry:
                continue
            name, sep, value = entry.partition("=")
            if not sep:
                name, value = "", entry
            name, value = name.strip(), value.strip()
            m = _HASHED.match(value)
            if m:
                digest = m.group(1).lower()
            else:
                if len(value) < 16:
                    raise ValueError(f"{source}: entry {lineno} is not sha256:<hex> and too short to be a key")
                log.warning("%s: entry %d is a raw API key; store `sha256:%s` instead", source, lineno, "<hash>")
                digest = hash_key(value)
            hashes[digest] = name or f"key-{digest[:8]}"
        return cls(hashes)

    @classmethod
    def from_settings(cls, api_keys: str | None, api_keys_file: Path | None) -> KeyRing:
        hashes: dict[str, str] = {}
        if api_keys:
            hashes.update(cls.parse(api_keys, "STORYMOTION_API_KEYS")._by_hash)
        if api_keys_file is not None:
            hashes.update(cls.parse(Path(api_keys_file).read_text(encoding="utf-8"), str(api_keys_file))._by_hash)
        return cls(hashes)


def check_bind(host: str, keyring: KeyRing) -> None:
    """Refuse to serve on a non-loopback address without keys (runtime.localnet's rule); say so
    when running open."""
    if not keyring.empty:
        log.info("API keys required (%d configured)", len(keyring))
        return
    localnet.check_bind(host, credentials=False, refusal=(
        f"refusing to serve on {host} without API keys: set STORYMOTION_API_KEYS or STORYMOTION_API_KEYS_FILE "
        "(entries `name=sha256:<hex>`), or bind to 127.0.0.1"))
    log.warning("no API keys configured: the gateway runs OPEN, bound to loopback %s only", host)
