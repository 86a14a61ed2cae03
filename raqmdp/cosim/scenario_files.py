"""The files of a scenario folder: its TOML, the .sumocfg or the plain sources that
netconvert turns into a net (in the raqmdp cache, never the user's folder), and the route
files (their order, vehicle ids, routes). Every problem raises `ScenarioError` naming the
file and what to fix; nothing here starts SUMO.
"""

from __future__ import annotations

import hashlib
import logging
import math
import os
import subprocess
import tempfile
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

logger = logging.getLogger(__name__)

NETCONVERT_OPTIONS = ("--offset.disable-normalization", "true")  # keep x as in .nod.xml


class ScenarioError(ValueError):
    """A scenario problem: `path` (file), `field` (what in it) and `message` (what to do).

    `problems`: every (field, message) found in one pass over the file; str() names them
    all, so a user fixes the file once, not once per field."""

    def __init__(
        self,
        path: str | Path,
        field: str,
        message: str,
        problems: list[tuple[str, str]] | None = None,
    ):
        super().__init__(str(path), field, message, problems)  # args: pickled as given
        self.path = str(path)
        self.field = field
        self.message = message
        self.problems = problems or [(field, message)]

    def __str__(self) -> str:
        if len(self.problems) == 1:
            return f"{self.path}: {self.field}: {self.message}"
        listed = "; ".join(f"{field}: {message}" for field, message in self.problems)
        return f"{self.path}: {len(self.problems)} problems: {listed}"


# ---------------------------------------------------------------------------- files


def read_toml(path: Path) -> dict:
    try:
        with path.open("rb") as handle:
            return tomllib.load(handle)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(path, "toml", f"not valid TOML: {exc}") from None


def parse_xml(path: Path) -> ET.Element:
    """Root element of an XML file; a ParseError becomes a ScenarioError with the line."""
    if not path.is_file():
        raise ScenarioError(path, "file", "does not exist")
    try:
        return ET.parse(path).getroot()
    except ET.ParseError as exc:
        line, column = exc.position
        raise ScenarioError(
            path, f"line {line}, column {column}", f"malformed XML ({exc}): fix the file"
        ) from None


def additional_files(cfg_path: Path) -> tuple[Path, ...]:
    """The .sumocfg's additional-files (resolved), each parsed (a ScenarioError names a
    malformed one)."""
    root = parse_xml(cfg_path)
    element = root.find(".//additional-files")
    value = "" if element is None else element.get("value") or ""
    out = tuple(
        (cfg_path.parent / item.strip()).resolve() for item in value.split(",") if item.strip()
    )
    for path in out:
        parse_xml(path)
    return out


def read_sumocfg(cfg_path: Path) -> tuple[Path, tuple[Path, ...]]:
    root = parse_xml(cfg_path)

    def option(name: str) -> str | None:
        element = root.find(f".//{name}")
        return None if element is None else element.get("value")

    net_value = option("net-file")
    if not net_value:
        raise ScenarioError(cfg_path, "input.net-file", "missing: name the .net.xml")
    route_value = option("route-files")
    if not route_value:
        raise ScenarioError(cfg_path, "input.route-files", "missing: name the .rou.xml")
    net = (cfg_path.parent / net_value).resolve()
    routes = tuple(
        (cfg_path.parent / item.strip()).resolve()
        for item in route_value.split(",")
        if item.strip()
    )
    parse_xml(net)
    for route in routes:
        check_route_order(route)
    return net, routes


def _sources(folder: Path) -> dict[str, list[Path]]:
    return {
        suffix: sorted(folder.glob(f"*{suffix}"))
        for suffix in (".nod.xml", ".edg.xml", ".con.xml", ".rou.xml", ".add.xml")
    }


def warn_if_stale(folder: Path, net: Path) -> None:
    sources = [
        p for suffix in (".nod.xml", ".edg.xml", ".con.xml") for p in _sources(folder)[suffix]
    ]
    for source in sources:
        parse_xml(source)
    if net.is_file() and any(p.stat().st_mtime > net.stat().st_mtime + 1.0 for p in sources):
        logger.warning(
            "%s is older than its plain sources in %s: rerun the netconvert "
            "command in that folder's README.md",
            net.name,
            folder,
        )


def _netconvert() -> Path:
    import sumo  # the eclipse-sumo wheel; never the system SUMO

    return Path(sumo.SUMO_HOME) / "bin" / "netconvert"


def cache_root() -> Path:
    base = os.environ.get("RAQMDP_CACHE_DIR") or os.environ.get("XDG_CACHE_HOME")
    root = Path(base) / "raqmdp" if base else Path.home() / ".cache" / "raqmdp"
    try:
        root.mkdir(parents=True, exist_ok=True)
        if os.access(root, os.W_OK):
            return root
    except OSError:
        pass
    root = Path(tempfile.gettempdir()) / f"raqmdp-{os.getuid()}"
    root.mkdir(parents=True, exist_ok=True)
    return root


def build_from_sources(folder: Path, toml_path: Path) -> tuple[Path, Path, tuple[Path, ...]]:
    found = _sources(folder)
    for suffix in (".nod.xml", ".edg.xml"):
        if len(found[suffix]) != 1:
            raise ScenarioError(
                toml_path,
                "scenario.sumocfg",
                f"not given, so the folder needs exactly one *{suffix} "
                f"(found {len(found[suffix])}) to build the net from",
            )
    if len(found[".con.xml"]) > 1:
        raise ScenarioError(folder, "*.con.xml", "at most one connection file is allowed")
    if not found[".rou.xml"]:
        raise ScenarioError(folder, "*.rou.xml", "no route file in the folder")
    inputs = found[".nod.xml"] + found[".edg.xml"] + found[".con.xml"]
    for source in inputs:
        parse_xml(source)
    for route in found[".rou.xml"]:
        check_route_order(route)
    netconvert = _netconvert()
    digest = hashlib.sha256(str(netconvert).encode())
    for source in inputs:
        digest.update(source.name.encode() + b"\0" + source.read_bytes())
    build = cache_root() / f"net-{folder.name}-{digest.hexdigest()[:16]}"
    build.mkdir(parents=True, exist_ok=True)
    net = build / f"{folder.name}.net.xml"
    if not net.is_file():
        args = [
            str(netconvert),
            "--node-files",
            str(inputs[0]),
            "--edge-files",
            str(inputs[1]),
            *NETCONVERT_OPTIONS,
        ]
        if found[".con.xml"]:
            args += ["--connection-files", str(found[".con.xml"][0])]
        partial = build / f"{folder.name}.{os.getpid()}.net.xml"
        import sumo

        env = {**os.environ, "SUMO_HOME": sumo.SUMO_HOME}
        result = subprocess.run(
            args + ["--output-file", str(partial)],
            capture_output=True,
            text=True,
            env=env,
            timeout=120,
        )
        if result.returncode != 0:
            raise ScenarioError(
                folder,
                "netconvert",
                f"failed on {[p.name for p in inputs]}: {(result.stderr or result.stdout).strip()}",
            )
        os.replace(partial, net)  # atomic: concurrent loaders never see half a net
    cfg = build / f"{folder.name}.sumocfg"
    route_list = ",".join(str(p) for p in found[".rou.xml"])
    additional = ",".join(str(p.resolve()) for p in sorted(folder.glob("*.add.xml")))
    extra = f'        <additional-files value="{additional}"/>\n' if additional else ""
    text = (
        f'<configuration>\n    <input>\n        <net-file value="{net}"/>\n'
        f'        <route-files value="{route_list}"/>\n{extra}    </input>\n'
        f"</configuration>\n"
    )
    if not cfg.is_file() or cfg.read_text() != text:
        partial_cfg = build / f"{folder.name}.{os.getpid()}.sumocfg"
        partial_cfg.write_text(text)
        os.replace(partial_cfg, cfg)
    return cfg, net, tuple(found[".rou.xml"])


# ---------------------------------------------------------------------------- routes

_DEPARTING = ("vehicle", "trip", "flow", "person", "personFlow", "container", "containerFlow")


def _depart_of(element: ET.Element) -> float | None:
    raw = element.get("depart") if element.get("depart") is not None else element.get("begin")
    try:
        return float(raw) if raw is not None else None
    except ValueError:
        return None  # "triggered", "now", ...: not a time to order by


def check_route_order(path: Path) -> None:
    root = parse_xml(path)
    last_time, last_id = -math.inf, None
    for element in root:
        if element.tag not in _DEPARTING:
            continue
        depart = _depart_of(element)
        if depart is None:
            continue
        if depart < last_time:
            raise ScenarioError(
                path,
                f"{element.tag} {element.get('id')!r} depart",
                f"{depart} comes after {last_id!r} departing at {last_time}: "
                f"SUMO needs route files sorted by depart time",
            )
        last_time, last_id = depart, element.get("id")


def route_ids(routes: tuple[Path, ...]) -> set[str]:
    ids: set[str] = set()
    for path in routes:
        for element in parse_xml(path):
            if element.tag in ("vehicle", "trip") and (vehicle_id := element.get("id")):
                ids.add(vehicle_id)
    return ids


def vehicle_routes(routes: tuple[Path, ...]) -> dict[str, tuple[str, ...]]:
    """vehicle id -> the edges of its route (a `route` reference or a nested <route>)
    for every <vehicle> of the route files; a vehicle whose route the files do not spell
    out (a <trip>, a route distribution) is left out."""
    named: dict[str, tuple[str, ...]] = {}
    out: dict[str, tuple[str, ...]] = {}
    for path in routes:
        for element in parse_xml(path):
            element_id = element.get("id")
            if element.tag == "route" and element_id:
                named[element_id] = tuple((element.get("edges") or "").split())
            elif element.tag == "vehicle" and element_id:
                nested = element.find("route")
                route = element.get("route")
                if nested is not None:
                    out[element_id] = tuple((nested.get("edges") or "").split())
                elif route is not None and route in named:
                    out[element_id] = named[route]
    return out


def route_definitions(routes: tuple[Path, ...]) -> dict[str, set[str]]:
    """tag -> the ids defined with that tag in the route files (vType, route, ...)."""
    out: dict[str, set[str]] = {}
    for path in routes:
        for element in parse_xml(path):
            if element_id := element.get("id"):
                out.setdefault(element.tag, set()).add(element_id)
    return out
