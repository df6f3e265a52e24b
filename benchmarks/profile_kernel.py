"""Where the vector env's compiled step spends its time: perf samples by numba function.

perf sees numba's machine code as anonymous JIT memory. This script maps it back: numba loads
each compiled library from its cache as an ELF object, and the object's labels (objdump)
name the functions in it, inlined callees included where LLVM kept them apart. The script
records the object of every library the step loads, steps the env's kernel in a warm loop
under ``perf record -e cpu-clock`` (a software clock: no hardware counters needed), and
prints the share of the samples in each function, then the hottest 256-byte ranges of the
functions asked for with ``--detail`` (offsets into their library's code, to read with
``objdump -d --start-address``; ``--keep DIR`` keeps the objects). ``--cold`` puts
``bench_training_step.learner_update`` (a stand-in for PPO's work between two env steps)
between steps; the time a step printed is then the kernel's alone.

Needs Linux ``perf`` (with ``perf_event_paranoid`` allowing it) and binutils (``objdump``,
``nm``, ``readelf``). The numba cache must hold the kernel already (run the env once): the
objects are taken as the cache gives them. Inlined functions show as their caller.

    python benchmarks/profile_kernel.py [--config configs/train/ppo_residual.yaml]
        [--envs 8] [--steps 20000] [--detail _step_block] [--keep DIR] [--cold]
"""

from __future__ import annotations

import argparse
import bisect
import collections
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
from bench_simulation import machine_description
from numba.core import codegen

#: (library name, library, ELF object) of every compiled library loaded from the cache
_LOADED: list[tuple[str, object, bytes]] = []
_unserialize = codegen.JITCodeLibrary._unserialize.__func__


def _record(cls: type, codegen_: object, state: tuple) -> object:
    library = _unserialize(cls, codegen_, state)
    if state[1] == "object":
        _LOADED.append((state[0], library, state[2][0]))
    return library


def _tool(name: str) -> str:
    path = shutil.which(name)
    if path is None:
        sys.exit(f"profile_kernel: needs {name!r} on the PATH (Linux perf and binutils)")
    return path


def _functions(library: object, obj: bytes, workdir: Path, name: str
               ) -> tuple[int, int, list[tuple[int, str]]] | None:
    # (start, end, [(offset, function)]) of one library's code in this process: the code
    # section's size from readelf, its labels from objdump, its address from one exported
    # symbol's (the library resolves those)
    path = workdir / f"{name}.o"
    path.write_bytes(obj)
    sections = subprocess.run([_tool("readelf"), "-SW", str(path)], capture_output=True,
                              text=True, check=True).stdout
    # the code is in .ltext (the large code model), .text left empty, or in .text
    found = re.findall(r"\]\s+(\.l?text)\s+\S+\s+\S+\s+\S+\s+([0-9a-f]+)", sections)
    if not found:
        return None
    section, size = max(((name, int(size, 16)) for name, size in found), key=lambda f: f[1])
    base = None
    symbols = subprocess.run([_tool("nm"), "--defined-only", str(path)], capture_output=True,
                             text=True, check=True).stdout
    for line in symbols.splitlines():
        offset, kind, symbol = line.split()[:3]
        if kind == "T":
            try:
                base = library.get_pointer_to_function(symbol) - int(offset, 16)
                break
            except Exception:  # a symbol the library does not resolve
                continue
    if base is None:
        return None
    listing = subprocess.run([_tool("objdump"), "-d", "--no-show-raw-insn", "-j", section,
                              str(path)], capture_output=True, text=True, check=True).stdout
    labels = []
    for line in listing.splitlines():
        label = re.match(r"^([0-9a-f]+) <(.+)>:$", line)
        if label:
            labels.append((int(label.group(1), 16), _demangle(label.group(2))))
    return base, base + size, labels


def _demangle(symbol: str) -> str:
    # numba's _ZN<length><part>...<length><part>B<version>...: the parts, dotted (the
    # CPython wrapper's and the C callback's marked)
    head, _, rest = symbol.partition("_ZN")
    parts, i = [], 0
    while i < len(rest) and rest[i].isdigit():
        j = i
        while rest[j].isdigit():
            j += 1
        n = int(rest[i:j])
        parts.append(rest[j:j + n])
        i = j + n
    if not parts:
        return symbol
    marker = " (CPython wrapper)" if parts[0] == "cpython" else \
        " (C callback)" if head.startswith("cfunc") else ""
    return ".".join(p for p in parts if p != "cpython") + marker


def main() -> None:
    """Profile the kernel and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/train/ppo_residual.yaml",
                        help="training config whose env_kwargs the env takes")
    parser.add_argument("--envs", type=int, default=8)
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--detail", nargs="*", default=[],
                        help="functions (substrings of their names) to list hot ranges of")
    parser.add_argument("--keep", help="directory to keep the libraries' objects in")
    parser.add_argument("--cold", action="store_true",
                        help="between two steps, bench_training_step's stand-in learner "
                             "update (PPO's policy network, one torch thread): the kernel "
                             "from the caches a training loop leaves it")
    args = parser.parse_args()
    perf = _tool("perf")
    codegen.JITCodeLibrary._unserialize = classmethod(_record)
    numba.set_num_threads(1)
    import gymnasium as gym

    import uavbuoy_gym
    from agents.training import load_config

    env_kwargs = load_config(args.config).env_kwargs
    venv = gym.make_vec(uavbuoy_gym.ENV_ID, num_envs=args.envs, threads=False,
                        **env_kwargs).unwrapped
    venv.reset(seed=0)
    venv._act[:] = 0.0
    kernel, kernel_args = venv._kernel, (*venv._step_all, venv._no_actions)
    for _ in range(200):
        kernel(*kernel_args)
    scratch = None if args.keep else tempfile.TemporaryDirectory(prefix="profile_kernel_")
    workdir = Path(args.keep or scratch.name)
    workdir.mkdir(parents=True, exist_ok=True)
    libraries = [r for name, lib, obj in _LOADED
                 if (r := _functions(lib, obj, workdir, name)) is not None]
    if not libraries:
        sys.exit("profile_kernel: no compiled library came from the numba cache; run the env "
                 "once (it fills the cache), then again")
    libraries.sort()
    data = workdir / "perf.data"
    recorder = subprocess.Popen([perf, "record", "-F", "10000", "-e", "cpu-clock", "-p",
                                 str(os.getpid()), "-o", str(data)],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    forward = None
    if args.cold:
        import torch
        from bench_training_step import learner_update

        torch.set_num_threads(1)
        forward = learner_update(venv.num_envs, venv.single_observation_space.shape[0])
    time.sleep(1.0)
    spent = 0.0
    for _ in range(args.steps):
        if forward is not None:
            forward()
        t0 = time.perf_counter()
        kernel(*kernel_args)
        spent += time.perf_counter() - t0
    per_step = spent / args.steps
    recorder.send_signal(2)
    recorder.wait()
    samples = subprocess.run([perf, "script", "-i", str(data), "-F", "ip,dso"],
                             capture_output=True, text=True, check=True).stdout
    starts = [lib[0] for lib in libraries]
    by_function: collections.Counter[str] = collections.Counter()
    by_range: collections.Counter[tuple[str, int]] = collections.Counter()
    total = 0
    for line in samples.splitlines():
        if "JIT" not in line and "perf-" not in line:
            continue  # not numba's code (Python, numpy, the kernel)
        ip = int(line.split()[0], 16)
        total += 1
        i = bisect.bisect_right(starts, ip) - 1
        if i < 0 or ip >= libraries[i][1]:
            by_function["(numba runtime, or a library compiled in this process)"] += 1
            continue
        offset = ip - libraries[i][0]
        labels = libraries[i][2]
        j = bisect.bisect_right([o for o, _ in labels], offset) - 1
        function = labels[j][1] if j >= 0 else "?"
        by_function[function] += 1
        if any(d in function for d in args.detail):
            by_range[(function, offset // 256 * 256)] += 1
    for key, value in machine_description().items():
        print(f"{key}: {value}")
    between = ", a learner update between steps" if args.cold else ""
    print(f"\n{args.config}, {args.envs} envs, one thread{between}: {per_step * 1e6:.1f} us "
          f"a step under perf; {total} samples in numba's code\n\n| share | function |\n"
          "|---|---|")
    for function, count in by_function.most_common(25):
        print(f"| {count / max(total, 1):.1%} | `{function}` |")
    if by_range:
        print("\n| share | function | offset in its library's code |\n|---|---|---|")
        for (function, offset), count in by_range.most_common(20):
            print(f"| {count / total:.2%} | `{function}` | {offset:#x} |")
    if args.keep:
        print(f"\nobjects and perf.data in {workdir}")
    else:
        scratch.cleanup()


if __name__ == "__main__":
    main()
