"""API keys, rate and concurrency limits, size limits and CORS for the gateway.

`install_security(app, gateway_settings, redis)` (gateway/security/install.py, called by
gateway.app.create_app) checks the bind address, adds the security middleware and CORS and
applies the size limits. It is imported on first use: the request checks (limits, budget,
keys) are used without a web server too (the CLI's generate), which need not import FastAPI.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from runtime.localnet import InsecureBind

if TYPE_CHECKING:  # what __getattr__ hands out, for the type checker
    from gateway.security.install import install_security

__all__ = ["InsecureBind", "install_security"]


def __getattr__(name: str) -> object:
    if name == "install_security":
        from gateway.security.install import install_security

        return install_security
    raise AttributeError(f"module 'gateway.security' has no attribute {name!r}")
