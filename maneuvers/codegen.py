"""Compiled NLP functions for CasADi solvers, cached on disk by a hash of their C source.

CasADi evaluates an expanded (SX) NLP in its virtual machine; the generated C code of the same
functions (objective, constraints, their Jacobian and the Lagrangian Hessian), compiled once,
evaluates them several times faster. ``compiled_nlp`` generates that C code with
``generate_dependencies``, hashes it together with the CasADi version, the compiler and its
flags, and compiles it to ``<cache_dir>/<name>_<hash>.so`` only when that file is missing.
The key is the generated source itself, never a file name alone: any change of the formulation
(a weight, a vehicle dimension, the horizon, the obstacle slots) changes the source and so the
hash, and a new CasADi version or new flags also give a new file. Compilation writes a
temporary file and renames it atomically, so concurrent processes never load a partial file.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

DEFAULT_FLAGS: tuple[str, ...] = ("-O1",)
"""gcc flags: -O1 compiles the N = 50 lane-change NLP (3.5 MB of C) in ~25 s on this machine;
-O2/-O3 take much longer for little gain on straight-line generated code."""


@dataclass(frozen=True)
class CompiledNlp:
    """A compiled NLP library: ``path`` of the shared object, ``key`` (the source hash) and
    whether this call compiled it (``compiled``) or found it in the cache."""

    path: Path
    key: str
    compiled: bool


def default_cache_dir() -> Path:
    """``$SSTI_PLAN_CACHE_DIR/maneuvers``, else ``$XDG_CACHE_HOME/ssti_plan/maneuvers``,
    else ``~/.cache/ssti_plan/maneuvers``."""
    env = os.environ.get("SSTI_PLAN_CACHE_DIR")
    if env:
        return Path(env) / "maneuvers"
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg) if xdg else Path.home() / ".cache"
    return base / "ssti_plan" / "maneuvers"


def source_key(c_source: str, compiler: str, flags: tuple[str, ...],
               casadi_version: str | None = None) -> str:
    """The cache key: sha256 of the C source, the CasADi version, the compiler and flags."""
    h = hashlib.sha256()
    for part in (casadi_version or ca.__version__, compiler, " ".join(flags), c_source):
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()[:20]


def compiled_nlp(name: str, nlp: dict, cache_dir: str | Path | None = None,
                 flags: tuple[str, ...] = DEFAULT_FLAGS, compiler: str = "gcc",
                 plugin: str = "ipopt", plugin_options: dict | None = None) -> CompiledNlp:
    """The compiled library of ``nlp`` (a CasADi NLP dict with x, p, f, g), from the cache or
    freshly compiled. Pass ``str(result.path)`` to ``casadi.nlpsol(name, plugin, ...)`` in
    place of the dict. The functions a solver plugin needs differ (FATROP's gradient has other
    outputs than IPOPT's), so the library is generated from an ``nlpsol`` of that ``plugin``
    with ``plugin_options`` (default: IPOPT, silenced) and the plugin is part of the key.

    Raises RuntimeError naming the compiler when it is missing or fails (a build-time error,
    not a per-tick status).
    """
    exe = shutil.which(compiler)
    if exe is None:
        raise RuntimeError(f"codegen: compiler {compiler!r} not found on PATH")
    out_dir = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    out_dir.mkdir(parents=True, exist_ok=True)
    opts = plugin_options if plugin_options is not None else {
        "expand": True, "print_time": False, "ipopt": {"print_level": 0, "sb": "yes"}}
    carrier = ca.nlpsol(f"{name}_gen", plugin, nlp, opts)
    with tempfile.TemporaryDirectory(dir=out_dir) as tmp:
        cwd = os.getcwd()
        try:
            os.chdir(tmp)  # generate_dependencies writes into the working directory
            carrier.generate_dependencies(f"{name}.c")
        finally:
            os.chdir(cwd)
        src_path = Path(tmp) / f"{name}.c"
        key = source_key(plugin + "\n" + src_path.read_text(), exe, flags)
        target = out_dir / f"{name}_{plugin}_{key}.so"
        if target.exists():
            return CompiledNlp(target, key, compiled=False)
        tmp_so = Path(tmp) / f"{name}.so"
        proc = subprocess.run([exe, "-fPIC", "-shared", *flags, str(src_path), "-o", str(tmp_so)],
                              capture_output=True, text=True, check=False)
        if proc.returncode != 0:
            raise RuntimeError(f"codegen: {compiler} failed on {name}.c: {proc.stderr[-2000:]}")
        os.replace(tmp_so, target)
    return CompiledNlp(target, key, compiled=True)
