"""Network addresses a person gives (a meshcat page's host, a Dask scheduler's address), checked
where they are read, with the name of where they came from (an option, an environment variable,
an API argument) in the error.

A light module (the standard library only): the command line checks its options with it before
it imports anything heavy.
"""

from __future__ import annotations

import ipaddress
import re

from deltatol.errors import InvalidParameterError

#: one label of a host name (RFC 1123): letters, digits and inner hyphens, at most 63 characters
_LABEL = re.compile(r"^(?!-)[A-Za-z0-9-]{1,63}(?<!-)$")
#: a scheduler address: an optional protocol, a host (an IPv6 address in brackets) and a port
_SCHEDULER = re.compile(r"^(?:(?P<protocol>[A-Za-z][A-Za-z0-9+.-]*)://)?(?P<host>\[[^\]]*\]|[^:/\[\]]*):(?P<port>\d+)$")
#: the protocols of Dask's comms a scheduler address may name
SCHEDULER_PROTOCOLS = ("tcp", "tls", "ws", "wss")
HOST_FORM = "a host name (letters, digits, '-' and '.', no spaces) or an IP address, such as 127.0.0.1, ::1 or 0.0.0.0"
SCHEDULER_FORM = "tcp://HOST:PORT (or tls://, ws://, wss://; an IPv6 host in brackets), such as tcp://127.0.0.1:8786"


def _host_problem(host: str) -> str:
    """Why ``host`` is not a host name or an IP address ("" when it is one)."""
    bare = host[1:-1] if host.startswith("[") and host.endswith("]") else host
    try:
        ipaddress.ip_address(bare)
        return ""
    except ValueError:
        pass
    if bare != host:
        return "brackets around what is not an IPv6 address"
    if not host:
        return "it is empty"
    if host != host.strip() or any(c.isspace() for c in host):
        return "it holds spaces"
    if len(host) > 253:
        return "it is longer than 253 characters"
    labels = host[:-1].split(".") if host.endswith(".") else host.split(".")
    if all(_LABEL.match(label) for label in labels):
        if labels[-1].isdigit():
            return "it ends in a number but is not an IP address"
        return ""
    return "a part between dots is not letters, digits and inner hyphens"


def check_host(host: object, source: str) -> str:
    """``host`` if it is a host name or an IP address, else :class:`InvalidParameterError` naming
    ``source`` (``--host``, ``host``) and the valid form."""
    if not isinstance(host, str):
        raise InvalidParameterError(source, host, f"a host is a string: {HOST_FORM}")
    problem = _host_problem(host)
    if problem:
        raise InvalidParameterError(source, host, f"not a host: {problem}; give {HOST_FORM}")
    return host


def check_scheduler(address: object, source: str) -> str:
    """``address`` if it has the form of a Dask scheduler's address, else
    :class:`InvalidParameterError` naming ``source`` (``--scheduler``, ``$DELTATOL_SCHEDULER``,
    ``scheduler``) and the valid form."""
    if not isinstance(address, str):
        raise InvalidParameterError(source, address, f"a scheduler address is a string: {SCHEDULER_FORM}")
    found = _SCHEDULER.match(address)
    if found is None:
        raise InvalidParameterError(source, address, f"not a scheduler address; give {SCHEDULER_FORM}")
    protocol, host, port = found.group("protocol"), found.group("host"), int(found.group("port"))
    if protocol is not None and protocol.lower() not in SCHEDULER_PROTOCOLS:
        raise InvalidParameterError(
            source,
            address,
            f"protocol {protocol!r} is not one of {', '.join(SCHEDULER_PROTOCOLS)}; give {SCHEDULER_FORM}",
        )
    problem = _host_problem(host)
    if problem:
        reason = f"its host {host!r} is not a host: {problem}; give {SCHEDULER_FORM}"
        raise InvalidParameterError(source, address, reason)
    if not 1 <= port <= 65535:
        raise InvalidParameterError(source, address, f"port {port} is not in 1-65535; give {SCHEDULER_FORM}")
    return address
