"""Transport security for the workspace cluster: only this server may submit work.

A Dask scheduler runs whatever a connected client sends it, and its workers run on the
machine that may hold the robot's serial port; an unauthenticated ``tcp://`` scheduler, even
on 127.0.0.1, lets any local user run code there. So every connection is mutual TLS:

- the LocalCluster started by default gets a throw-away CA and certificate made at start
  (:func:`local_security`, ``distributed.security.Security.temporary``), held only in this
  process's memory: a client without it is refused at the TLS handshake;
- an existing cluster (``--dask-scheduler``) must be ``tls://HOST:PORT`` with its CA and a
  client certificate in ``--dask-tls DIR`` (:func:`remote_security`); a ``tcp://`` address
  is refused.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

TLS_FILES = ("ca.pem", "client.pem", "client-key.pem")


def local_security() -> Any:
    """Temporary mutual-TLS credentials for a LocalCluster and its one client."""
    from distributed.security import Security

    return Security.temporary()


def remote_security(scheduler: str, tls_dir: str | None) -> Any:
    """Credentials for ``--dask-scheduler``; ValueError saying what is missing."""
    from distributed.security import Security

    if not scheduler.startswith("tls://"):
        raise ValueError(
            f"--dask-scheduler {scheduler!r}: only tls:// schedulers are accepted (an "
            "unauthenticated scheduler runs code from anyone who reaches it); start it with "
            "--tls-ca-file/--tls-cert/--tls-key and pass the client credentials with --dask-tls DIR"
        )
    if not tls_dir:
        raise ValueError(
            f"--dask-scheduler {scheduler!r} needs --dask-tls DIR holding {', '.join(TLS_FILES)}"
        )
    paths = [Path(tls_dir) / name for name in TLS_FILES]
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        raise ValueError(f"--dask-tls {tls_dir!r}: missing {', '.join(missing)}")
    ca, cert, key = (str(p) for p in paths)
    return Security(tls_ca_file=ca, tls_client_cert=cert, tls_client_key=key, require_encryption=True)
