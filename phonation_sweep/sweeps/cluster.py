"""Where a sweep's dask cluster listens, and how it reaches a remote one: loopback and TLS.

* :func:`local_cluster` starts the sweep's own LocalCluster with every listener (scheduler,
  nannies, worker processes, and the dashboard if one is asked for) on 127.0.0.1; the dashboard
  is off unless an address is given (:func:`dashboard_address` reads ``PORT``, ``:PORT`` or
  ``HOST:PORT``; an empty host is 127.0.0.1, all interfaces only when asked, e.g. ``0.0.0.0:8787``).
* :func:`tls_security` builds the :class:`distributed.security.Security` of a client from a CA
  file, a certificate and a key (PEM), after checking that each file can be read and parsed; with
  none given, dask's configuration (``distributed.comm.tls.*``) applies as in any dask client.
* :func:`connect` opens the client to an existing scheduler (``tcp://`` or ``tls://``) and turns
  a scheduler whose certificate does not verify, or one that cannot be reached, into one line.
* :func:`short_message_logs`: both shorten dask's logs of recent messages (a debugging aid), which
  would otherwise keep the last 1000 batches sent over each connection, each task's study with
  them: the memory of the sweep's process (and a local cluster's scheduler in it) grew with the
  size of the study's axes times 1000 per worker.

Workers execute the study's point function, and a client unpickles what the scheduler sends:
connect only to a cluster you trust (docs/sweeps.md, "Security").
"""
from __future__ import annotations

import re
import ssl

LOOPBACK = "127.0.0.1"
#: batches of messages dask keeps per connection for debugging (its default: 1000)
MESSAGE_LOG_LENGTH = 10


def short_message_logs() -> None:
    """Set dask's ``distributed.admin.low-level-log-length`` to :data:`MESSAGE_LOG_LENGTH` in this
    process (before a cluster or a client is made: each connection reads it when it is opened;
    a local cluster's nannies hand it to their worker processes).  Each logged batch of messages
    to a worker holds its tasks, and each of our tasks carries the study (about 100 kB in memory
    for two axes of 1000 values): with dask's default the client's process held up to 1000 of
    them per worker."""
    import dask

    dask.config.set({"distributed.admin.low-level-log-length": MESSAGE_LOG_LENGTH})


class ClusterError(RuntimeError):
    """A cluster that cannot be used as asked (unreadable certificate, unverified scheduler, no
    scheduler at the address); printed as ``error: ...`` (exit code 2 in the CLI)."""

    user_facing = True


def dashboard_address(text: str) -> str:
    """``HOST:PORT`` of the dashboard from ``PORT``, ``:PORT`` or ``HOST:PORT`` (empty host:
    127.0.0.1; port 0: any free port).  Raises ValueError naming the value."""
    host, _, port = str(text).strip().rpartition(":")
    host = host.strip("[]") or LOOPBACK
    if not port.isdigit() or not 0 <= int(port) <= 65535:
        raise ValueError(f"dashboard address {text!r} is not HOST:PORT with a port in 0..65535")
    return f"[{host}]:{int(port)}" if ":" in host else f"{host}:{int(port)}"


def local_cluster(workers: int, dashboard: str | None = None):
    """A LocalCluster of ``workers`` single-threaded worker processes, every listener on 127.0.0.1
    (the scheduler, the nannies in this process, the worker processes, and the small HTTP servers
    dask gives each of them for health and metrics, on free ports); the scheduler's dashboard only
    if ``dashboard`` gives its address (:func:`dashboard_address`), the workers' never; dask's
    message logs short (:func:`short_message_logs`)."""
    import logging

    from distributed import LocalCluster

    from ..physics.kernel import ENV

    short_message_logs()
    if dashboard is None:   # dask's HTTP server (health, metrics) stays, on a free loopback port
        http = {"dashboard_address": None, "scheduler_kwargs": {"dashboard": False,
                                                                "dashboard_address": f"{LOOPBACK}:0"}}
    else:
        http = {"dashboard_address": dashboard_address(dashboard)}
    return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host=LOOPBACK,
                        worker_dashboard_address=None, silence_logs=logging.ERROR,
                        env={ENV: "on"}, **http)     # workers always run compiled (physics/kernel.py)


def tls_security(ca_file: str, cert: str, key: str | None = None, *,
                 names: tuple[str, str, str] = ("ca_file", "cert", "key")):
    """The client :class:`~distributed.security.Security` for a ``tls://`` scheduler: the cluster's
    CA certificate ``ca_file``, this client's certificate ``cert`` and its private key ``key`` (PEM
    files; ``key`` may be omitted if ``cert`` holds it).  Encryption is then required.  A missing,
    unreadable or unparsable file raises :class:`ClusterError` naming the option (``names``: the
    three labels, e.g. the CLI's ``--tls-ca-file``) and the path."""
    from distributed.security import Security

    wanted = ("CERTIFICATE", "CERTIFICATE", "PRIVATE KEY")   # PEM blocks each file must hold
    for label, path, what in zip(names, (ca_file, cert, key), wanted):
        if path is None:
            continue
        try:
            with open(path, "rb") as f:
                text = f.read(1 << 20).decode("ascii", "replace")
        except OSError as exc:
            raise ClusterError(f"{label} {str(path)!r}: cannot read it: {exc.strerror or exc}") from None
        if not re.search(f"-----BEGIN ([A-Z]+ )?{what}-----", text):
            raise ClusterError(f"{label} {str(path)!r}: no PEM {what.lower()} in it (-----BEGIN {what}-----)")
    sec = Security(tls_ca_file=str(ca_file), tls_client_cert=str(cert),
                   tls_client_key=None if key is None else str(key), require_encryption=True)
    try:
        ssl.create_default_context(cafile=str(ca_file))
    except ssl.SSLError as exc:
        raise ClusterError(f"{names[0]} {str(ca_file)!r}: not a PEM CA certificate ({_reason(exc)})") from None
    try:
        sec.get_connection_args("client")
    except ssl.SSLError as exc:
        which = f"{names[1]} {str(cert)!r}" + ("" if key is None else f" / {names[2]} {str(key)!r}")
        why = "the key does not belong to the certificate" if "MISMATCH" in str(exc) else \
            "not a usable certificate and private key"
        raise ClusterError(f"{which}: {why} ({_reason(exc)})") from None
    return sec


def connect(scheduler: str, security=None, timeout: str = "20s"):
    """A :class:`distributed.Client` of the scheduler at ``scheduler`` (``tcp://`` or ``tls://``);
    ``security``: a :class:`~distributed.security.Security`, else dask's configuration (its
    ``distributed.comm.tls`` keys, or a ``distributed.client.security-loader``).  Raises
    :class:`ClusterError` in one line if a ``tls://`` address has no certificates, if the
    scheduler's certificate does not verify against the CA, or if nothing answers."""
    import dask
    from distributed import Client
    from distributed.security import Security

    sec = security if security is not None else Security()   # what dask's configuration gives
    loader = security is None and dask.config.get("distributed.client.security-loader", None)
    if str(scheduler).startswith("tls://") and not loader:    # a site's loader supplies its own
        if not (sec.tls_ca_file and (sec.tls_client_cert or sec.tls_client_key)):
            raise ClusterError(f"scheduler {scheduler!r} needs TLS certificates: give --tls-ca-file, --tls-cert "
                               "and --tls-key (Python: security=tls_security(...)), or set dask's "
                               "distributed.comm.tls.ca-file / client.cert / client.key configuration")
        try:
            sec.get_connection_args("client")
        except (OSError, ValueError) as exc:   # ssl.SSLError is an OSError
            raise ClusterError(f"the TLS configuration for {scheduler!r} cannot be used: {_reason(exc)}") from None
    short_message_logs()
    try:
        return Client(scheduler, security=security, timeout=timeout)
    except (OSError, TimeoutError) as exc:
        unverified = _verify_failure(exc)
        if unverified:
            raise ClusterError(f"refused the dask scheduler at {scheduler!r}: its TLS certificate does not "
                               f"verify against the CA ({unverified})") from None
        hint = " (did the scheduler refuse this client's certificate?)" if "SSL" in str(exc) else ""
        raise ClusterError(f"cannot connect to the dask scheduler at {scheduler!r}: {_reason(exc)}{hint}") from None


def _verify_failure(exc: BaseException) -> str:
    """The verification message if ``exc`` (or an exception it was raised from) is a failed
    certificate check, else ''."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        seen.add(id(exc))
        if isinstance(exc, ssl.SSLCertVerificationError):
            return exc.verify_message or _reason(exc)
        if "CERTIFICATE_VERIFY_FAILED" in str(exc) or "certificate verify failed" in str(exc):
            return "certificate verify failed"
        exc = exc.__cause__ or exc.__context__
    return ""


def _reason(exc: BaseException) -> str:
    """One line for ``exc``: an SSLError's reason, else its message."""
    text = getattr(exc, "reason", None) if isinstance(exc, ssl.SSLError) else None
    text = text or str(exc) or type(exc).__name__
    return " ".join(str(text).split())
