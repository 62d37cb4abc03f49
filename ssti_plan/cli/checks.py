"""Validation at the command-line boundary: numbers, input files, output paths, listen address.

Every check raises :class:`~ssti_plan.cli.errors.CliError` (exit 2) naming the option or the
file; the number types are argparse ``type=`` functions, so argparse names the option.
Bounds (docs/cli.md): maps (RNDF/MDF) at most :data:`MAX_MAP_BYTES`, config and scenario YAML
at most :data:`MAX_YAML_BYTES`; inputs must be regular files (not a directory, FIFO, device).
"""

from __future__ import annotations

import argparse
import ipaddress
import math
import os
import re
import stat
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from ssti_plan.cli.errors import CliError
from ssti_plan.validation import first_non_finite

MAX_MAP_BYTES = 64 * 2**20
"""The largest RNDF/MDF file the command line reads (64 MiB; the real maps are < 1 MiB)."""
MAX_YAML_BYTES = 2**20
"""The largest config or scenario YAML file the command line reads (1 MiB)."""
PLOT_FORMATS = (".png", ".pdf", ".svg", ".svgz", ".eps", ".ps", ".jpg", ".jpeg", ".tif",
                ".tiff", ".webp")
"""File endings the figure writers accept (matplotlib formats that need no extra software)."""

# ------------------------------------------------------------------------------- numbers


def _bound(value: float) -> str:
    return f"{value:g}"


def number(lo: float | None = None, hi: float | None = None, *, lo_open: bool = False,
           hi_open: bool = False, integer: bool = False) -> Callable[[str], float]:
    """An argparse ``type=``: a finite number (an integer with ``integer``) in the range."""
    parts = []
    if lo is not None:
        parts.append(f"{'>' if lo_open else '>='} {_bound(lo)}")
    if hi is not None:
        parts.append(f"{'<' if hi_open else '<='} {_bound(hi)}")
    kind = "an integer" if integer else "a finite number"
    wanted = kind + (f" {' and '.join(parts)}" if parts else "")

    def parse(text: str) -> Any:
        try:
            value = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {wanted}, got {text!r}") from None
        if (not integer and not math.isfinite(value)) or (
            lo is not None and (value <= lo if lo_open else value < lo)) or (
            hi is not None and (value >= hi if hi_open else value > hi)
        ):
            raise argparse.ArgumentTypeError(f"must be {wanted}, got {text!r}")
        return value

    parse.__name__ = "integer" if integer else "number"
    parse.range_text = " and ".join(parts)  # type: ignore[attr-defined]  # for --help texts
    return parse


finite_numbers = first_non_finite  # the dotted key of the first NaN/inf in nested data


# ------------------------------------------------------------------------------- input files

_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISSOCK, "a socket"))


class DeprecatedAlias(argparse.Action):
    """An option's old spelling (``--speed`` for ``--speed-mps``): accepted, with a warning on
    stderr, and hidden from ``--help``, so that scripts written against it keep working."""

    def __init__(self, option_strings: list[str], dest: str, new: str, **kwargs: Any) -> None:
        kwargs["help"] = argparse.SUPPRESS
        super().__init__(option_strings, dest, **kwargs)
        self.new = new

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: Any, option_string: str | None = None) -> None:
        print(f"{parser.prog}: {option_string} is deprecated, use {self.new}", file=sys.stderr)
        setattr(namespace, self.dest, values)


def option(p: argparse.ArgumentParser, new: str, *, old: str | None = None,
           required: bool = False, **kwargs: Any) -> None:
    """``p.add_argument(new, **kwargs)``, with ``old`` as a :class:`DeprecatedAlias` of it. A
    required option with an alias goes on the parser's ``required_options`` list: the parser
    of ``ssti_plan.cli`` checks it after parsing, so that either spelling satisfies it."""
    dest = kwargs.setdefault("dest", new.lstrip("-").replace("-", "_"))
    if old is None:
        p.add_argument(new, required=required, **kwargs)
        return
    action = p.add_argument(new, required=required, **kwargs)  # required: shown so in --help
    p.add_argument(old, action=DeprecatedAlias, new=new, dest=dest, type=kwargs.get("type"),
                   metavar=kwargs.get("metavar"), choices=kwargs.get("choices"))
    if required:
        if not hasattr(p, "required_options"):
            p.required_options = []  # type: ignore[attr-defined]
        p.required_options.append(action)  # type: ignore[attr-defined]


def _size(n: int) -> str:
    return f"{n / 2**20:.1f} MiB" if n >= 2**20 else f"{n} bytes"


def _bad_file(name: str, message: str, field: str | None) -> CliError:
    return CliError(f"{name}: {message}", type="bad_file", file=name, field=field)


def path_text(name: str, field: str | None, type: str = "bad_file") -> str:
    """``name`` is usable as a path: not empty, no NUL byte (the OS cannot take them)."""
    problem = "an empty path" if not name else ("a NUL byte in the path" if "\0" in name
                                                  else None)
    if problem is not None:
        raise CliError(f"{name!r}: {problem}", type=type, file=name, field=field)
    return name


def _stat(path: Path, name: str, field: str) -> os.stat_result | None:
    """``os.stat`` of an output path; None when it does not exist; exit 2 when it cannot be
    used at all (too long, a loop of links, no permission to look)."""
    try:
        return os.stat(path)
    except (FileNotFoundError, NotADirectoryError):
        return None
    except OSError as exc:
        raise _bad_output(name, f"cannot use this path: {exc.strerror or exc}", field) from None


def read_input(name: str, what: str, limit: int, field: str | None = None,
               *, keep: bool = True) -> bytes:
    """The bytes of regular file ``name`` of at most ``limit`` bytes (``what``: "map",
    "config file", ... for the message). Opening never blocks (a FIFO is rejected), reading
    never goes past ``limit + 1`` bytes. ``keep=False`` only checks (reads nothing when the
    file's size is known) and returns ``b""``."""
    path_text(name, field)
    try:
        fd = os.open(name, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise _bad_file(name, f"no such {what}", field) from None
    except OSError as exc:
        raise _bad_file(name, f"cannot open the {what}: {exc.strerror or exc}", field) from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = next((k for test, k in _KINDS if test(st.st_mode)), "not a regular file")
            raise _bad_file(name, f"is {kind}, expected a regular {what}", field)
        too_big = f"larger than the {_size(limit)} limit for a {what}"
        if st.st_size > limit:
            raise _bad_file(name, f"{_size(st.st_size)}, {too_big}", field)
        if not keep and st.st_size > 0:
            return b""
        # pseudo-files (procfs) report size 0: read, but never past the limit
        with os.fdopen(fd, "rb") as fh:
            fd = -1  # the file object owns it now
            data = fh.read(limit + 1)
    except OSError as exc:
        raise _bad_file(name, f"cannot read the {what}: {exc.strerror or exc}", field) from None
    finally:
        if fd >= 0:
            os.close(fd)
    if len(data) > limit:
        raise _bad_file(name, too_big, field)
    return b"" if not keep else data


def read_text(name: str, what: str, field: str | None = None) -> str:
    """A YAML input (config, scenario): bounded by :data:`MAX_YAML_BYTES`, UTF-8 text."""
    data = read_input(name, what, MAX_YAML_BYTES, field)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise _bad_file(name, f"is not UTF-8 text (byte 0x{data[exc.start]:02x} at offset "
                              f"{exc.start}): a {what} is YAML text", field) from None
    if "\x00" in text:
        raise _bad_file(name, f"is a binary file (NUL byte at offset {text.index(chr(0))}): "
                              f"a {what} is YAML text", field)
    return text


def check_config_file(name: str | None, field: str = "--config") -> None:
    """A ``--config FILE`` is a regular, bounded UTF-8 file (the loader reads it again)."""
    if name is not None:
        read_text(name, "config file", field)


def load_map(name: str, *, strict: bool = False, field: str | None = None,
             base: str | Path | None = None, builtin_first: bool = False):
    """A parsed RNDF or MDF: a path (relative to ``base`` when given) of a regular file of at
    most :data:`MAX_MAP_BYTES`, else a built-in map name. ParseError for a malformed file."""
    import rndf

    def builtin():
        return rndf.load_builtin(name, strict=strict)

    path_text(name, field)
    if builtin_first and name in rndf.builtin_names():
        return builtin()
    path = Path(name) if base is None or Path(name).is_absolute() else Path(base) / name
    if os.path.lexists(path):
        read_input(str(path), "map file", MAX_MAP_BYTES, field, keep=False)
        from ssti_plan.interop import MissingExtraError, load_network

        try:
            return load_network(path) or rndf.load(path, strict=strict)
        except MissingExtraError as exc:
            raise CliError(f"{name}: {exc}", type="missing_dependency", file=name,
                           field=field) from None
    if name in rndf.builtin_names():
        return builtin()
    raise _bad_file(name, "no such file or built-in map (built-in: "
                          + ", ".join(rndf.builtin_names()) + ")", field)


def kind_of(obj: Any) -> str:
    import rndf

    return "an RNDF" if isinstance(obj, rndf.RoadNetwork) else "an MDF"


# ------------------------------------------------------------------------------- outputs


def _writable_place(path: Path, name: str, field: str) -> None:
    """The nearest existing folder above ``path`` is a writable directory."""
    anc = path.absolute().parent
    while (st := _stat(anc, name, field)) is None and anc != anc.parent:
        anc = anc.parent
    if st is None or not stat.S_ISDIR(st.st_mode):
        raise _bad_output(name, f"cannot create it: {anc} is not a directory", field)
    if not os.access(anc, os.W_OK | os.X_OK):
        raise _bad_output(name, f"cannot create it: {anc} is not writable", field)


def _bad_output(name: str, message: str, field: str) -> CliError:
    return CliError(f"{name}: {message}", type="bad_output", file=name, field=field)


def output_file(name: str, field: str, formats: tuple[str, ...] | None = None) -> Path:
    """An output file path: a known format (``formats``: endings), not a directory or other
    non-regular file, writable or creatable (the folders are made when it is written)."""
    path = Path(path_text(name, field, "bad_output"))
    if formats is not None and path.suffix.lower() not in formats:
        ending = f"{path.suffix!r}" if path.suffix else "no file ending"
        raise _bad_output(name, f"unknown figure format ({ending}); use one of "
                                + " ".join(formats), field)
    st = _stat(path, name, field)
    if st is None:
        _writable_place(path, name, field)
    elif stat.S_ISDIR(st.st_mode):
        raise _bad_output(name, "is a directory, expected an output file", field)
    elif not stat.S_ISREG(st.st_mode):
        raise _bad_output(name, "exists and is not a regular file", field)
    elif not os.access(path, os.W_OK):
        raise _bad_output(name, "is not writable", field)
    return path


def output_dir(name: str, field: str) -> Path:
    """An output folder: an existing writable directory or one that can be created."""
    path = Path(path_text(name, field, "bad_output"))
    st = _stat(path, name, field)
    if st is None:
        _writable_place(path / "x", name, field)
    elif not stat.S_ISDIR(st.st_mode):
        raise _bad_output(name, "exists and is not a directory", field)
    elif not os.access(path, os.W_OK | os.X_OK):
        raise _bad_output(name, "is not writable", field)
    return path


@contextmanager
def writing(name: str | Path, field: str, *, folder: bool = False) -> Iterator[None]:
    """Make the folders of ``name`` (or the folder ``name``) and turn an OSError while writing
    into a :class:`CliError` naming the output."""
    path = Path(name)
    try:
        (path if folder else path.parent).mkdir(parents=True, exist_ok=True)
        yield
    except OSError as exc:
        raise _bad_output(str(name), f"cannot write: {exc.strerror or exc}", field) from None


# ------------------------------------------------------------------------------- listen address

_LABEL = re.compile(r"(?!-)[A-Za-z0-9-]{1,63}(?<!-)")


def host(text: str) -> str:
    """An argparse ``type=``: an IP address or a DNS host name (RFC 1123)."""
    try:
        return str(ipaddress.ip_address(text))
    except ValueError:
        pass
    name = text[:-1] if text.endswith(".") else text
    if not name or len(name) > 253 or not all(_LABEL.fullmatch(p) for p in name.split(".")):
        raise argparse.ArgumentTypeError(f"{text!r} is not an IP address or a host name")
    return text


def check_listen(host_name: str, port: int, host_field: str, port_field: str) -> None:
    """The service can listen on ``host_name:port``: it resolves and a socket binds to it."""
    import socket

    try:
        infos = socket.getaddrinfo(host_name, port, type=socket.SOCK_STREAM)
    except (socket.gaierror, UnicodeError) as exc:
        raise CliError(f"{host_field} {host_name}: cannot resolve the address: "
                       f"{getattr(exc, 'strerror', None) or exc}", field=host_field) from None
    family, kind, proto, _, addr = infos[0]
    try:
        with socket.socket(family, kind, proto) as sock:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            sock.bind(addr)
    except OSError as exc:
        import errno

        field = port_field if exc.errno in (errno.EADDRINUSE, errno.EACCES) else host_field
        raise CliError(f"cannot listen on {host_name}:{port}: {exc.strerror or exc}",
                       field=field) from None
