"""Where a module's Zenoh session comes from: one place, loopback and explicit by default.

Every process of the system opens its session through `open_session`, so topology (router on a
known port, every module listening on `127.0.0.1:0`, multicast scouting off) and security profiles
(a Zenoh config file with TLS / user-password / ACL) are a configuration change, never a code change.
"""
from __future__ import annotations

import json
import os
import socket
from dataclasses import dataclass, field, replace
from pathlib import Path

import zenoh

from shared.bus.keys import validate_chunk

DEFAULT_ROUTER = "tcp/127.0.0.1:7447"
"""The supervisor's router endpoint when nothing else is said (the rmw_zenoh convention)."""


@dataclass(frozen=True)
class BusSettings:
    """Session settings; `from_env` reads the CGDA_* variables the supervisor hands to its modules."""
    mode: str = "peer"
    connect: tuple[str, ...] = (DEFAULT_ROUTER,)
    listen: tuple[str, ...] = ("tcp/127.0.0.1:0",)
    namespace: str | None = None
    config_file: Path | None = None
    prefix: str = "teoSim"
    connect_timeout: float | None = None   # seconds; set for clients that must fail fast (ls, console)
    extra: dict[str, object] = field(default_factory=dict)   # any Zenoh config path → JSON value

    @classmethod
    def from_env(cls, env: os._Environ[str] | dict[str, str] = os.environ) -> "BusSettings":
        s = cls()
        if env.get("CGDA_CONNECT"):
            s = replace(s, connect=tuple(split_endpoints(env["CGDA_CONNECT"])))
        if env.get("CGDA_LISTEN"):
            s = replace(s, listen=tuple(split_endpoints(env["CGDA_LISTEN"])))
        if env.get("CGDA_NAMESPACE"):
            s = replace(s, namespace=env["CGDA_NAMESPACE"])
        if env.get("CGDA_ZENOH_CONFIG"):
            s = replace(s, config_file=Path(env["CGDA_ZENOH_CONFIG"]))
        if env.get("CGDA_PREFIX"):
            s = replace(s, prefix=env["CGDA_PREFIX"])
        return s

    @classmethod
    def from_flags(cls, connect: str | None = None, listen: str | None = None, namespace: str | None = None,
                   config: Path | str | None = None, prefix: str | None = None,
                   env: os._Environ[str] | dict[str, str] = os.environ) -> "BusSettings":
        """The environment (`from_env`) overridden by each flag given: what every module and tool opens.

        `connect` and `listen` are comma-separated endpoints, as on the command line.
        """
        s = cls.from_env(env)
        if connect is not None:
            s = replace(s, connect=tuple(split_endpoints(connect)))
        if listen is not None:
            s = replace(s, listen=tuple(split_endpoints(listen)))
        if namespace is not None:
            s = replace(s, namespace=namespace)
        if config is not None:
            s = replace(s, config_file=Path(config))
        if prefix is not None:
            s = replace(s, prefix=validate_chunk(prefix, "prefix"))
        return s

    def to_env(self) -> dict[str, str]:
        """The variables that make a child process open a session joined to this one's network."""
        env = {"CGDA_CONNECT": ",".join(self.connect), "CGDA_PREFIX": self.prefix,
               "CGDA_LISTEN": ",".join(self.listen)}
        if self.namespace:
            env["CGDA_NAMESPACE"] = self.namespace
        if self.config_file:
            env["CGDA_ZENOH_CONFIG"] = str(self.config_file)
        return env

    def zenoh_config(self) -> zenoh.Config:
        validate_chunk(self.prefix, "prefix")
        cfg = zenoh.Config.from_file(str(self.config_file)) if self.config_file else zenoh.Config()
        values: dict[str, object] = {
            "mode": self.mode,
            "listen/endpoints": list(self.listen),
            "connect/endpoints": list(self.connect),
            "scouting/multicast/enabled": False,
            "scouting/gossip/enabled": True,
            "timestamping/enabled": True,   # latched (advanced) publishers need it
        }
        if self.mode == "router":
            values["scouting/delay"] = 0     # a router scouts for no one; opening took 0.5 s
        if self.namespace:
            values["namespace"] = self.namespace
        if self.connect_timeout is not None:
            values["connect/timeout_ms"] = int(self.connect_timeout * 1000)
            values["connect/exit_on_failure"] = True
        values.update(self.extra)
        for path, value in values.items():
            cfg.insert_json5(path, json.dumps(value))
        return cfg


def open_session(settings: BusSettings) -> zenoh.Session:
    """Opens a session; a busy listen port or an unreachable router (with connect_timeout) raises."""
    try:
        return zenoh.open(settings.zenoh_config())
    except zenoh.ZError as exc:
        raise ConnectionError(
            f"cannot open a Zenoh session (listen {list(settings.listen)}, connect {list(settings.connect)}"
            f"{', namespace ' + settings.namespace if settings.namespace else ''}): {exc}") from exc


def free_endpoint() -> str:
    """A loopback TCP endpoint whose port is free right now: for a router of a test or a benchmark."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def split_endpoints(text: str) -> list[str]:
    return [part.strip() for part in text.split(",") if part.strip()]
