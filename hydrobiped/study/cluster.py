"""Connecting to Ray: a private local instance, or an existing cluster.

Local (no ``address``): ``ray.init`` with ``num_cpus=workers`` (default: all
cores), no dashboard, and the node address set to the loopback interface so
that every Ray server listens on 127.0.0.1 only (Ray binds its servers to the
node's address; ``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0`` makes Ray take the
loopback address as this node's).  Token authentication stays on
(``RAY_AUTH_MODE=token``, the default of current Ray; a local instance makes
its own token).  With ``address`` the cluster's own settings apply; the
driver needs the cluster's token (``RAY_AUTH_TOKEN`` or
``RAY_AUTH_TOKEN_PATH``, or Ray's default token file).
"""

from __future__ import annotations

import os

from hydrobiped.errors import UserError

__all__ = ["connect", "disconnect"]


def connect(workers: int | None, address: str | None) -> bool:
    """Start or join Ray; True when a local instance was started here.  Call
    it before anything imports ``ray`` (Ray reads these settings at import)."""
    os.environ.setdefault("RAY_AUTH_MODE", "token")
    if address is None:
        os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
    os.environ.setdefault("RAY_DEDUP_LOGS", "0")
    import ray
    if ray.is_initialized():
        return False
    import logging
    kw = dict(logging_level=logging.WARNING, log_to_driver=False)
    if address is None:
        ray.init(num_cpus=workers or os.cpu_count() or 1, _node_ip_address="127.0.0.1",
                 include_dashboard=False, **kw)
        return True
    try:
        ray.init(address=address, **kw)
    except ray.exceptions.AuthenticationError:
        raise UserError(f"--address {address}: the cluster refused this machine's token "
                        "(set RAY_AUTH_TOKEN, or copy the output of `ray get-auth-token` on "
                        "the head to ~/.ray/auth_token)") from None
    except (ConnectionError, ValueError, TimeoutError) as exc:
        raise UserError(f"--address {address}: cannot connect to a Ray cluster there "
                        f"({str(exc).splitlines()[0] if str(exc) else type(exc).__name__})"
                        ) from None
    return True


def disconnect(started: bool) -> None:
    import ray
    if started:
        ray.shutdown()
