"""Which map format a file is, and loading any of them into the planner's road network.

A file is a Lanelet2 map when it ends in ``.osm`` or its XML root is ``<osm``, a CommonRoad
scenario when it ends in ``.xml`` and its root is ``<commonRoad`` (or the root says so under
another name); anything else is left to the RNDF/MDF parser. :func:`content_format` is the one
detector: :func:`map_format` applies it to a file's first bytes and suffix, the HTTP service to
an uploaded document's text.
"""

from __future__ import annotations

import re
import threading
import weakref
from collections import OrderedDict
from pathlib import Path
from typing import Literal

from rndf import RoadNetwork
from ssti_plan.interop.lanelets import ImportedMap

MapFormat = Literal["lanelet2", "commonroad"]

SNIFF_BYTES = 4096
"""How much of a file is read to find its XML root element."""

_ROOT = re.compile(rb"<(?!\?|!)([A-Za-z][\w.-]*)")


def xml_root(head: bytes | str) -> str | None:
    """The name of the root element of an XML document from its first bytes (lower case; None
    when the document does not start with ``<`` after a byte-order mark and white space, or
    names no element)."""
    if isinstance(head, str):
        head = head[:SNIFF_BYTES].encode("utf-8", "replace")
    head = head.removeprefix(b"\xef\xbb\xbf")   # a UTF-8 byte-order mark
    m = _ROOT.search(head) if head.lstrip()[:1] == b"<" else None
    return m.group(1).decode("ascii", "replace").lower() if m else None


def content_format(head: bytes | str, suffix: str = "") -> MapFormat | None:
    """The format of a document from its first bytes (or text) and its file suffix: the XML
    root decides (``<osm``, ``<commonRoad``), else the suffix (``.osm``; an ``.xml`` that is not
    XML goes to the CommonRoad reader, which names the problem); None otherwise."""
    root = xml_root(head)
    if root == "osm":
        return "lanelet2"
    if root == "commonroad":
        return "commonroad"
    suffix = suffix.lower()
    if suffix == ".osm":
        return "lanelet2"
    if suffix == ".xml" and root is None:
        return "commonroad"   # unreadable or not XML: the CommonRoad reader names the problem
    return None


def map_format(path: str | Path) -> MapFormat | None:
    """``"lanelet2"``, ``"commonroad"`` or None (not one of these: RNDF, MDF or unknown)."""
    p = Path(path)
    head = b""
    try:
        if p.is_file():   # never open a FIFO or a device (opening one may block)
            with open(p, "rb") as fh:
                head = fh.read(SNIFF_BYTES)
    except OSError:
        head = b""
    return content_format(head, p.suffix)


#: the imported maps of the networks loaded here, so that a consumer holding only the network
#: (the simulator) finds its real lane bounds and speed limits; bounded like the routing cache
KEEP = 8
_SEEN: OrderedDict[int, tuple[weakref.ref, ImportedMap]] = OrderedDict()
_LOCK = threading.Lock()


def _remember(imported: ImportedMap) -> ImportedMap:
    with _LOCK:
        _SEEN[id(imported.network)] = (weakref.ref(imported.network), imported)
        while len(_SEEN) > KEEP:
            _SEEN.popitem(last=False)
    return imported


def imported_of(network: RoadNetwork) -> ImportedMap | None:
    """The :class:`ImportedMap` a network loaded by :func:`load_imported` came from (None for
    an RNDF, or once :data:`KEEP` later imports have pushed it out)."""
    with _LOCK:
        hit = _SEEN.get(id(network))
    return hit[1] if hit is not None and hit[0]() is network else None


def load_imported(path: str | Path) -> ImportedMap:
    """The :class:`ImportedMap` of a Lanelet2 or CommonRoad file (ValueError for another)."""
    fmt = map_format(path)
    if fmt == "lanelet2":
        from ssti_plan.interop.lanelet2_map import load_lanelet2

        return _remember(load_lanelet2(path))
    if fmt == "commonroad":
        from ssti_plan.interop.commonroad_scenario import load_commonroad_map

        return _remember(load_commonroad_map(path))
    raise ValueError(f"{path}: neither a Lanelet2 (.osm) map nor a CommonRoad (.xml) scenario")


def load_network(path: str | Path) -> RoadNetwork | None:
    """The road network of a Lanelet2 or CommonRoad file, None when the file is neither (the
    caller then reads it as an RNDF/MDF)."""
    if map_format(path) is None:
        return None
    return load_imported(path).network
