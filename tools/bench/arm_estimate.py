"""ARM speed estimates without ARM hardware: guest instruction counts of one
`liftfeat bench` iteration under qemu-user, and llvm-mca cycles of the inner
kernel loops; together they give milliseconds per board, as estimates.

Instruction counter: qemu-aarch64 7.2 (Debian) has no TCG plugins, so qemu
runs with ``-d in_asm,exec,nochain -D FIFO``: every translated block is
logged once with its instructions (``IN:``), and, with chaining off, every
execution of a block as a ``Trace`` line. The counter reads the FIFO as it
is written (nothing on disk), sizes each block from the ``IN:`` listing
that precedes its first execution, and sums sizes over executions, per
symbol. ``--verify-loop`` checks it on ``tools/bench/mca/count_loop.c``.

One iteration of ``liftfeat bench`` is two extractions and one matching;
``--iters 1`` runs two iterations (one untimed warm-up), ``--iters 2``
three, so the difference of the two counts is one iteration, without load,
image synthesis or start-up. Counts are measured at small sizes and fitted
linearly in the pixel count; the 640 x 480 figure is an extrapolation.

Nothing is built here: pass the aarch64 ``liftfeat`` (statically linked,
cross-built as in CONTRIBUTING.md) and, for ``--verify-loop``, the static
aarch64 build of ``count_loop.c``. Python standard library only.

    python -m tools.bench.arm_estimate --binary target-arm/aarch64-unknown-linux-gnu/release/liftfeat \\
        --verify-loop /tmp/count_loop --json-out /tmp/arm.json
"""

import argparse
import json
import os
import pathlib
import re
import subprocess
import sys
import tempfile
import threading
from collections import Counter

#: Folder of the committed llvm-mca inputs (extracted loop bodies).
MCA_DIR = pathlib.Path(__file__).resolve().parent / "mca"
#: Bytes read from the qemu log per step.
CHUNK = 1 << 22
#: One executed block: cpu index, host address of the translation, guest pc, symbol.
TRACE = re.compile(rb"Trace (\d+): (0x[0-9a-f]+) \[[0-9a-f]+/([0-9a-f]+)/[0-9a-f]+/[0-9a-f]+\] ?([^\n]*)\n")
#: One translated block: the "IN:" header and its instruction lines.
IN_BLOCK = re.compile(rb"^IN:[^\n]*\n((?:0x[0-9a-f]+:[^\n]*\n)*)", re.M)
#: Instruction lines in the body of an IN block.
INSN = re.compile(rb"^0x([0-9a-f]+):", re.M)
#: Loop body of count_loop.c: instructions per iteration.
LOOP_BODY_INSNS = 6
#: Iteration counts of the loop check.
LOOP_ITERS = (1_000_000, 3_000_000)

#: Where the instructions of a run go: the first rule that matches the
#: demangled symbol names the part.
PARTS = (
    ("native conv3x3 (NEON)", ("native::conv3x3",)),
    ("native stem/normal head, other", ("liftfeat::native",)),
    ("tract f32 matmul kernels (asm)", ("arm64simd_mmm_f32", "arm64fp16_mmm", "arm64simd_mmv_f32")),
    ("tract int matmul kernels (asm)", ("arm64simd_mmm_i32", "arm64simd_mmv_i32")),
    ("tract other asm kernels", ("arm64simd_", "arm64fp16_", "arm64_")),
    ("tract packing, im2col, ops", ("tract_linalg", "tract_core", "tract_onnx", "tract_data", "tract_hir", "tract_nnef")),
    ("matching (liftfeat-core)", ("liftfeat_core::matching",)),
    ("decode, sampling, quant (liftfeat-core)", ("liftfeat_core",)),
    ("liftfeat runtime", ("liftfeat::",)),
    ("libc, allocator, memcpy", ("mem", "malloc", "free", "_int_", "__libc", "str", "realloc", "calloc")),
)

#: Boards: profile name, the core llvm-mca models, the clock assumed (GHz, the
#: vendor's top clock of the module family; not read from the profile, which
#: names only the core).
BOARDS = (
    ("raspberry-pi-4", "cortex-a72", 1.8),
    ("raspberry-pi-5", "cortex-a76", 2.4),
    ("rock-5b", "cortex-a76", 2.4),
    ("jetson-orin-nano", "cortex-a78", 1.5),
    ("jetson-orin-nx", "cortex-a78", 2.0),
    ("jetson-agx-orin", "cortex-a78", 2.2),
    ("jetson-xavier-nx", "carmel", 1.9),
)
#: Cores llvm-mca runs the loops on.
MCA_CPUS = ("cortex-a72", "cortex-a76", "cortex-a78", "carmel")


class ExecCounter:
    """Sums guest instructions over the blocks of a qemu ``-d in_asm,exec,nochain`` log.

    Feed the log in pieces of any size with :meth:`feed`, then read
    :meth:`result`. A block's size is the instruction count of the last
    ``IN:`` listing before its first ``Trace`` line; a later listing
    followed by a trace of the same host address (a retranslation after a
    flush of the code buffer) replaces it from then on.
    """

    def __init__(self):
        self._rest = b""
        self._pending = None
        self._size = {}
        self._symbol = {}
        self._counts = Counter()
        self._parsed = {}
        self._by_symbol = Counter()
        self.total = 0
        self.traces = 0
        self.blocks = 0
        self.unsized = 0
        self.cpus = set()

    def feed(self, data: bytes) -> None:
        """Counts the complete lines of ``self._rest + data``, keeps the tail."""
        data = self._rest + data
        end = data.rfind(b"\n") + 1
        # An IN block still being listed at the end waits for the next piece.
        last_in = data.rfind(b"\nIN:", 0, end) + 1
        if last_in == 0 and not data.startswith(b"IN:"):
            last_in = -1
        if last_in >= 0 and data.find(b"\n\n", last_in, end) < 0:
            end = last_in
        self._rest = data[end:]
        self._chunk(data[:end])

    def close(self) -> None:
        """Counts what is left (a log that ends without a newline)."""
        if self._rest:
            rest, self._rest = self._rest + b"\n", b""
            self._chunk(rest)
        self._flush()

    def _chunk(self, data: bytes) -> None:
        at = 0
        head = 0 if data.startswith(b"IN:") else data.find(b"\nIN:") + 1
        while head > 0 or (head == 0 and data.startswith(b"IN:")):
            block = IN_BLOCK.match(data, head)
            self._traces(data, at, head)
            self._pending = len(INSN.findall(block.group(1)))
            self.blocks += 1
            at = block.end()
            head = data.find(b"\nIN:", at - 1) + 1
            if head == 0:
                break
        self._traces(data, at, len(data))

    def _traces(self, data: bytes, start: int, end: int) -> None:
        if self._pending is not None:
            first = TRACE.search(data, start, end)
            if first is None:
                return
            self._sized(first)
            start = first.end()
        # Every execution of a block logs the same line: count lines at C
        # speed, parse each distinct one once.
        lines = Counter(data[start:end].split(b"\n"))
        for line, n in lines.items():
            if not line.startswith(b"Trace "):
                continue
            parsed = self._parsed.get(line)
            if parsed is None:
                m = TRACE.match(line + b"\n")
                if m is None:
                    continue
                parsed = self._parsed[line] = (m.group(1), m.group(2))
            cpu, ptr = parsed
            self._counts[ptr] += n
            self.traces += n
            self.cpus.add(cpu)

    def _sized(self, m: "re.Match") -> None:
        """The first trace after an IN block: that block's execution."""
        cpu, ptr, _, sym = m.groups()
        old = self._size.get(ptr)
        if old is not None and old != self._pending:
            self._retire(ptr)
        self._size[ptr] = self._pending
        self._symbol[ptr] = sym
        self._pending = None
        self._counts[ptr] += 1
        self.traces += 1
        self.cpus.add(cpu)

    def _retire(self, ptr: bytes) -> None:
        n = self._counts.pop(ptr, 0)
        size = self._size.get(ptr)
        if size is None:
            self.unsized += n
            return
        self.total += n * size
        self._by_symbol[self._symbol.get(ptr, b"")] += n * size

    def _flush(self) -> None:
        for ptr in list(self._counts):
            self._retire(ptr)

    def result(self) -> dict:
        """Totals after :meth:`close`: instructions, per symbol, and the log's shape."""
        return {
            "instructions": self.total,
            "by_symbol": {s.decode(errors="replace"): n for s, n in self._by_symbol.most_common()},
            "traces": self.traces,
            "blocks": self.blocks,
            "unsized_traces": self.unsized,
            "cpus": sorted(int(c) for c in self.cpus),
        }


def count_log(chunks) -> dict:
    """Runs an :class:`ExecCounter` over an iterable of byte strings."""
    c = ExecCounter()
    for piece in chunks:
        c.feed(piece)
    c.close()
    return c.result()


_LEGACY = re.compile(r"^_ZN((?:\d+[^\d]\S*?)*)(?:17h[0-9a-f]{16})?E$")


def demangle(sym: str) -> str:
    """Rust legacy-mangled ``_ZN...17h<hash>E`` as ``a::b::c``; other names unchanged."""
    if not sym.startswith("_ZN") or not sym.endswith("E"):
        return sym
    body, parts, i = sym[3:-1], [], 0
    while i < len(body):
        j = i
        while j < len(body) and body[j].isdigit():
            j += 1
        if j == i:
            return sym
        n = int(body[i:j])
        parts.append(body[j:j + n])
        i = j + n
    if parts and re.fullmatch(r"h[0-9a-f]{16}", parts[-1]):
        parts.pop()
    out = "::".join(parts)
    for code, text in (("$LT$", "<"), ("$GT$", ">"), ("$u20$", " "), ("$RF$", "&"),
                       ("$C$", ","), ("$u7b$", "{"), ("$u7d$", "}"), ("..", "::"), ("$SP$", "@"),
                       ("$BP$", "*"), ("$u27$", "'"), ("$u5b$", "["), ("$u5d$", "]"), ("$LP$", "("),
                       ("$RP$", ")"), ("$u3b$", ";")):
        out = out.replace(code, text)
    return out


def part_of(sym: str) -> str:
    """The part of :data:`PARTS` a (demangled) symbol belongs to."""
    for name, keys in PARTS:
        if any(k in sym for k in keys):
            return name
    return "other"


def parts(by_symbol: dict) -> dict:
    """Instruction counts per part, from per-symbol (mangled) counts."""
    out = Counter()
    for sym, n in by_symbol.items():
        out[part_of(demangle(sym))] += n
    return dict(out.most_common())


def diff_counts(a: dict, b: dict) -> dict:
    """``b - a`` per key (missing keys count zero)."""
    return {k: b.get(k, 0) - a.get(k, 0) for k in sorted(set(a) | set(b), key=lambda k: -(b.get(k, 0) - a.get(k, 0)))}


def linear_fit(xs, ys):
    """Least-squares line ``y = intercept + slope x``; returns (slope, intercept, max relative residual)."""
    n = len(xs)
    if n < 2 or n != len(ys):
        raise ValueError("need two or more (x, y) pairs")
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    if sxx == 0:
        raise ValueError("all x equal")
    slope = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx
    intercept = my - slope * mx
    resid = max(abs(intercept + slope * x - y) / abs(y) for x, y in zip(xs, ys) if y)
    return slope, intercept, resid


def parse_size(s: str):
    """``WxH`` as (W, H)."""
    w, h = s.lower().split("x")
    return int(w), int(h)


def qemu_count(qemu, cpu, argv, env=None, sysroot="/usr/aarch64-linux-gnu"):
    """Runs ``argv`` under qemu-user with the block logs into a FIFO; returns (counts, stdout)."""
    with tempfile.TemporaryDirectory(prefix="arm-count-") as tmp:
        fifo = os.path.join(tmp, "log")
        os.mkfifo(fifo)
        cmd = [qemu, "-L", sysroot, "-cpu", cpu, "-d", "in_asm,exec,nochain", "-D", fifo, *argv]
        full_env = dict(os.environ, **(env or {}))
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=full_env)
        out = {}

        def drain(name, stream):
            out[name] = stream.read()

        readers = [threading.Thread(target=drain, args=(k, s)) for k, s in (("out", proc.stdout), ("err", proc.stderr))]
        for t in readers:
            t.start()
        counter = ExecCounter()
        # Buffered: read(CHUNK) waits for a whole chunk, not for one line.
        with open(fifo, "rb") as log:
            while True:
                piece = log.read(CHUNK)
                if not piece:
                    break
                counter.feed(piece)
        counter.close()
        rc = proc.wait()
        for t in readers:
            t.join()
        if rc != 0:
            raise RuntimeError(f"{' '.join(cmd)} exited {rc}: {out.get('err', b'').decode(errors='replace')[-2000:]}")
        return counter.result(), out["out"].decode(errors="replace")


def parse_mca(text: str) -> list:
    """The code regions of an llvm-mca report: name, iterations, instructions, cycles, IPC, block throughput."""
    regions = []
    chunks = re.split(r"^\[\d+\] Code Region(?: - (\S*))?\s*$", text, flags=re.M)
    # Without markers, llvm-mca prints one unnamed report.
    named = [(None, chunks[0])] if len(chunks) == 1 else list(zip(chunks[1::2], chunks[2::2]))
    for name, body in named:
        fields = {}
        for key, pat in (("iterations", r"^Iterations:\s+(\d+)"), ("instructions", r"^Instructions:\s+(\d+)"),
                         ("cycles", r"^Total Cycles:\s+(\d+)"), ("ipc", r"^IPC:\s+([\d.]+)"),
                         ("block_rthroughput", r"^Block RThroughput:\s+([\d.]+)"),
                         ("dispatch_width", r"^Dispatch Width:\s+(\d+)")):
            m = re.search(pat, body, re.M)
            if m:
                fields[key] = float(m.group(1))
        if "cycles" in fields and fields.get("iterations"):
            fields["cycles_per_iteration"] = fields["cycles"] / fields["iterations"]
            fields["instructions_per_iteration"] = fields["instructions"] / fields["iterations"]
            regions.append({"region": name or "", **fields})
    return regions


#: Per-iteration counts in an extract's first comment lines: ``# work: N fmla.4s`` etc.
WORK = re.compile(r"^#\s*work:\s*(\d+)\s+(\S+)\s+(.*)$", re.M)


def mca_extract(llvm_mca: str, path: pathlib.Path, mcpu: str, iterations: int = 200) -> dict:
    """llvm-mca of one committed extract on one core; the extract's ``# work:`` lines say what one iteration computes."""
    text = path.read_text()
    proc = subprocess.run([llvm_mca, "-mtriple=aarch64", f"-mcpu={mcpu}", f"-iterations={iterations}", str(path)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        return {"extract": path.stem, "mcpu": mcpu, "error": proc.stderr.strip().splitlines()[-1:]}
    regions = parse_mca(proc.stdout)
    work = [{"count": int(n), "op": op, "what": what.strip()} for n, op, what in WORK.findall(text)]
    out = {"extract": path.stem, "mcpu": mcpu, "regions": regions, "work": work}
    if regions:
        r = regions[0]
        out["cycles_per_iteration"] = r["cycles_per_iteration"]
        out["ipc"] = r["instructions_per_iteration"] / r["cycles_per_iteration"]
        for w in work:
            w["per_cycle"] = w["count"] / r["cycles_per_iteration"]
    return out


# --- extracting loops from an aarch64 objdump -----------------------------------------------

_OBJ_INSN = re.compile(r"^\s*([0-9a-f]+):\s+[0-9a-f]{8}\s+(\S+)\s*(.*?)\s*$")
_OBJ_FUNC = re.compile(r"^([0-9a-f]+) <(.*)>:$")
_BRANCH_TARGET = re.compile(r"^(?P<pre>.*?)\b(?P<addr>[0-9a-f]+) <[^>]*>$")


def objdump_functions(text: str, contains: str) -> dict:
    """``{symbol: [(addr, mnemonic, operands)]}`` of the functions of an objdump whose (demangled) name holds ``contains``."""
    funcs, cur = {}, None
    for line in text.splitlines():
        m = _OBJ_FUNC.match(line)
        if m:
            name = m.group(2)
            if name.startswith((".", "$")):
                # A local label inside the current function (assembly kernels).
                continue
            cur = name if contains in demangle(name) or contains in name else None
            if cur:
                funcs[cur] = []
            continue
        if cur:
            m = _OBJ_INSN.match(line)
            if m:
                ops = re.sub(r"\s*//.*$", "", m.group(3))
                funcs[cur].append((int(m.group(1), 16), m.group(2), ops))
    return funcs


def loops(insns: list) -> list:
    """Innermost loops of a function: (start index, end index inclusive) of each backward branch."""
    addr_at = {a: i for i, (a, _, _) in enumerate(insns)}
    found = []
    for i, (a, mn, ops) in enumerate(insns):
        if not (mn.startswith("b") or mn.startswith("cb") or mn.startswith("tb")) or mn in ("bl", "blr", "br", "bic", "bif", "bit", "bsl", "bfi", "bfxil"):
            continue
        m = _BRANCH_TARGET.match(ops)
        if not m:
            continue
        target = int(m.group("addr"), 16)
        if target <= a and target in addr_at:
            found.append((addr_at[target], i))
    inner = [lp for lp in found if not any(o != lp and lp[0] <= o[0] and o[1] <= lp[1] for o in found)]
    return sorted(set(inner))


def loop_asm(insns: list, start: int, end: int, region: str) -> str:
    """The loop ``insns[start..=end]`` as llvm-mca input, its back branch aimed at a local label."""
    lines = [f"# LLVM-MCA-BEGIN {region}", ".Lloop:"]
    for a, mn, ops in insns[start:end + 1]:
        m = _BRANCH_TARGET.match(ops)
        if m:
            ops = m.group("pre") + (".Lloop" if int(m.group("addr"), 16) == insns[start][0] else ".Lout")
        lines.append(f"\t{mn}\t{ops}".rstrip())
    lines += ["# LLVM-MCA-END", ".Lout:"]
    return "\n".join(lines) + "\n"


# --- the estimate --------------------------------------------------------------------------

#: IPC assumed for instructions outside the loops that llvm-mca models (glue,
#: packing, quantize/dequantize, allocator): an assumption, not a measurement.
OTHER_IPC = 1.0
#: Which committed extract gives the IPC of each part (by precision-free part name).
PART_EXTRACT = {
    "native conv3x3 (NEON)": "conv3x3_neon",
    "tract f32 matmul kernels (asm)": "tract_mmm_f32_8x8",
    "matching (liftfeat-core)": "matching_f32_tile",
}
#: The llvm-mca model standing in for each board core (LLVM 22 models cortex-a76
#: and cortex-a78 with its Cortex-A57 model, as cortex-a72; Neoverse N1 is the
#: A76's server twin and has its own model; Carmel has none).
MCA_MODEL = {"cortex-a72": "cortex-a72", "cortex-a76": "neoverse-n1", "cortex-a78": "neoverse-n1",
             "carmel": "neoverse-n1"}


def bench_argv(binary, size, iters, precision):
    w, h = size
    return [binary, "bench", "--size", f"{w}x{h}", "--iters", str(iters), "--threads", "1",
            "--precision", precision, "--json"]


def count_iteration(qemu, cpu, binary, size, precision, iters=(1, 2), env=None, log=print):
    """Instructions of one bench iteration at ``size``: the count at ``iters[1]`` minus ``iters[0]``."""
    runs = []
    for it in iters:
        counts, out = qemu_count(qemu, cpu, bench_argv(binary, size, it, precision), env)
        report = json.loads(out.strip().splitlines()[-1])
        runs.append((counts, report))
        log(f"  {size[0]}x{size[1]} {precision} --iters {it}: {counts['instructions']:,} instructions, "
            f"{counts['traces']:,} blocks run, cpus {counts['cpus']}")
    (a, _), (b, report) = runs
    per_part = diff_counts(parts(a["by_symbol"]), parts(b["by_symbol"]))
    n = iters[1] - iters[0]
    return {
        "size": f"{size[0]}x{size[1]}",
        "pixels": size[0] * size[1],
        "precision": precision,
        "iterations_subtracted": list(iters),
        "instructions_per_iteration": (b["instructions"] - a["instructions"]) / n,
        "parts_per_iteration": {k: v / n for k, v in per_part.items()},
        "instructions_total": [a["instructions"], b["instructions"]],
        "unsized_traces": a["unsized_traces"] + b["unsized_traces"],
        "cpus": sorted(set(a["cpus"]) | set(b["cpus"])),
        "report": {k: report.get(k) for k in ("host_isa", "native_isa", "native_stem", "native_normals",
                                              "matching_isa_f32", "matching_isa_i8", "keypoints", "matches")},
    }


def fit_precision(rows, target_pixels):
    """Linear fit of instructions per iteration (and per part) in the pixel count, evaluated at ``target_pixels``."""
    xs = [r["pixels"] for r in rows]
    slope, icpt, resid = linear_fit(xs, [r["instructions_per_iteration"] for r in rows])
    part_names = sorted({k for r in rows for k in r["parts_per_iteration"]})
    at = {}
    for p in part_names:
        ys = [r["parts_per_iteration"].get(p, 0) for r in rows]
        s, c, _ = linear_fit(xs, ys) if any(ys) else (0.0, 0.0, 0.0)
        at[p] = max(0.0, c + s * target_pixels)
    match = at.get("matching (liftfeat-core)", 0.0)
    iteration = icpt + slope * target_pixels
    return {
        "slope_per_pixel": slope,
        "intercept": icpt,
        "max_relative_residual": resid,
        "iteration_at_target": iteration,
        "extract_at_target": (iteration - match) / 2,
        "parts_at_target": at,
        "extract_parts_at_target": {p: v / 2 for p, v in at.items() if p != "matching (liftfeat-core)"},
    }


def board_estimates(fits, mca, ghz_of=None):
    """Milliseconds of one extract per board and precision: each part's instructions over its IPC, at the clock."""
    ipc = {(m["extract"], m["mcpu"]): m.get("ipc") for m in mca if m.get("ipc")}
    rows = []
    for board, core, ghz in BOARDS:
        model = MCA_MODEL[core]
        row = {"board": board, "core": core, "mca_model": model, "ghz": ghz}
        for prec, fit in fits.items():
            cycles = best = 0.0
            top = max((v for (e, c), v in ipc.items() if c == model and not e.endswith("_peak")),
                      default=OTHER_IPC)
            for part, n in fit["extract_parts_at_target"].items():
                part_ipc = ipc.get((PART_EXTRACT.get(part, ""), model))
                cycles += n / (part_ipc or OTHER_IPC)
                best += n / (part_ipc or top)
            row[f"{prec}_ms"] = cycles / (ghz * 1e6)
            row[f"{prec}_ms_optimistic"] = best / (ghz * 1e6)
        rows.append(row)
    return rows


def verify_loop(qemu, cpu, loop_binary, log=print):
    """Counts ``count_loop`` at two iteration counts; the difference must be the body's 6 instructions per iteration."""
    got = []
    for n in LOOP_ITERS:
        counts, out = qemu_count(qemu, cpu, [loop_binary, str(n)])
        got.append(counts["instructions"])
        log(f"  count_loop {n}: {counts['instructions']:,} instructions ({out.strip()})")
    expected = LOOP_BODY_INSNS * (LOOP_ITERS[1] - LOOP_ITERS[0])
    diff = got[1] - got[0]
    return {"iterations": list(LOOP_ITERS), "instructions": got, "difference": diff, "expected": expected,
            "relative_error": (diff - expected) / expected}


def find_tool(names):
    for n in names:
        for d in os.environ.get("PATH", "").split(os.pathsep):
            p = os.path.join(d, n)
            if os.access(p, os.X_OK):
                return p
    return names[0]


def markdown(result) -> str:
    """The tables of a result, in Markdown."""
    out = []
    if "verify_loop" in result:
        v = result["verify_loop"]
        out.append(f"Counter check (count_loop.c, qemu -cpu {result['qemu_cpu']}): difference {v['difference']:,} "
                   f"instructions, expected {v['expected']:,} (error {v['relative_error']:+.2e})\n")
    if result.get("counts"):
        out.append("| precision | size | instructions / iteration | conv3x3 NEON | tract f32 mmm | tract other | matching |")
        out.append("|---|---|---|---|---|---|---|")
        for r in result["counts"]:
            p = r["parts_per_iteration"]
            tract_other = sum(v for k, v in p.items() if k.startswith("tract") and "f32 matmul" not in k)
            out.append(f"| {r['precision']} | {r['size']} | {r['instructions_per_iteration'] / 1e6:.1f} M | "
                       f"{p.get('native conv3x3 (NEON)', 0) / 1e6:.1f} M | "
                       f"{p.get('tract f32 matmul kernels (asm)', 0) / 1e6:.1f} M | {tract_other / 1e6:.1f} M | "
                       f"{p.get('matching (liftfeat-core)', 0) / 1e6:.2f} M |")
        out.append("")
    if result.get("fits"):
        t = result["target"]
        out.append(f"| precision | instructions / pixel (fit) | intercept | max residual | {t} iteration (extrapolated) | {t} extract |")
        out.append("|---|---|---|---|---|---|")
        for prec, f in result["fits"].items():
            out.append(f"| {prec} | {f['slope_per_pixel']:.0f} | {f['intercept'] / 1e6:.1f} M | "
                       f"{f['max_relative_residual']:.1%} | {f['iteration_at_target'] / 1e9:.2f} G | "
                       f"{f['extract_at_target'] / 1e9:.2f} G |")
        if "int8" in result["fits"] and "fp32" in result["fits"]:
            ratio = result["fits"]["int8"]["extract_at_target"] / result["fits"]["fp32"]["extract_at_target"]
            out.append(f"\nint8 / fp32 instructions per extract at {t}: {ratio:.2f}")
        out.append("")
    if result.get("mca"):
        out.append("| extract | mcpu | cycles / iteration | IPC | multiply-adds |")
        out.append("|---|---|---|---|---|")
        for m in result["mca"]:
            if "error" in m:
                out.append(f"| {m['extract']} | {m['mcpu']} | no model | | |")
                continue
            work = "; ".join(f"{w['per_cycle']:.2f} {w['op']}/cycle" for w in m["work"])
            out.append(f"| {m['extract']} | {m['mcpu']} | {m['cycles_per_iteration']:.2f} | {m['ipc']:.2f} | {work} |")
        out.append("")
    if result.get("boards"):
        precs = list(result["fits"])
        out.append("| board | core (llvm-mca model) | GHz | " + " | ".join(f"{p} ms (optimistic)" for p in precs) + " |")
        out.append("|---|---|---|" + "---|" * len(precs))
        for b in result["boards"]:
            cells = " | ".join(f"{b[p + '_ms']:.0f} ({b[p + '_ms_optimistic']:.0f})" for p in precs)
            out.append(f"| {b['board']} | {b['core']} ({b['mca_model']}) | {b['ghz']} | {cells} |")
        out.append("")
    return "\n".join(out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="Every figure printed is an estimate: qemu counts instructions, not time; "
                                        "llvm-mca models the loops with ideal caches.")
    ap.add_argument("--binary", help="aarch64 liftfeat (static); without it no instructions are counted")
    ap.add_argument("--qemu", default="qemu-aarch64-static")
    ap.add_argument("--cpu", default="cortex-a76", help="qemu CPU model (cortex-a76 has the dot product)")
    ap.add_argument("--sizes", default="64x64,128x96,160x128", help="sizes counted, multiples of 32")
    ap.add_argument("--target", default="640x480", help="size the fit is extrapolated to")
    ap.add_argument("--precisions", default="fp32,int8")
    ap.add_argument("--iters", default="1,2", help="the two --iters whose difference is counted")
    ap.add_argument("--verify-loop", metavar="BIN", help="static aarch64 build of tools/bench/mca/count_loop.c")
    ap.add_argument("--llvm-mca", default=None, help="llvm-mca (default: llvm-mca-22 or llvm-mca on PATH)")
    ap.add_argument("--mcpus", default="cortex-a72,cortex-a76,cortex-a78,neoverse-n1,carmel")
    ap.add_argument("--mca-dir", default=str(MCA_DIR))
    ap.add_argument("--counts-json", help="reuse the counts of an earlier --json-out instead of running qemu")
    ap.add_argument("--json-out", help="write the whole result here")
    ap.add_argument("--extract", nargs=2, metavar=("OBJDUMP_TXT", "SYMBOL"),
                    help="list the innermost loops of the functions named SYMBOL in an `aarch64-linux-gnu-objdump -d` "
                         "listing and print each as llvm-mca input, then exit")
    args = ap.parse_args(argv)
    log = lambda s: print(s, file=sys.stderr, flush=True)

    if args.extract:
        text = pathlib.Path(args.extract[0]).read_text()
        for name, insns in objdump_functions(text, args.extract[1]).items():
            for k, (s, e) in enumerate(loops(insns)):
                body = insns[s:e + 1]
                ops = Counter(mn for _, mn, _ in body)
                print(f"# {demangle(name)} loop {k}: {e - s + 1} instructions at {body[0][0]:#x}, "
                      + ", ".join(f"{n} {mn}" for mn, n in ops.most_common(6)))
                print(loop_asm(insns, s, e, f"loop{k}"))
        return 0

    result = {"qemu_cpu": args.cpu, "target": args.target}
    if args.verify_loop:
        log("counter check:")
        result["verify_loop"] = verify_loop(args.qemu, args.cpu, args.verify_loop, log)
    target = parse_size(args.target)
    if args.counts_json:
        old = json.loads(pathlib.Path(args.counts_json).read_text())
        result["counts"] = old.get("counts", [])
        result.setdefault("verify_loop", old.get("verify_loop"))
    elif args.binary:
        iters = tuple(int(i) for i in args.iters.split(","))
        result["counts"] = []
        for prec in args.precisions.split(","):
            for size in args.sizes.split(","):
                log(f"counting {prec} {size} under qemu -cpu {args.cpu}:")
                result["counts"].append(count_iteration(args.qemu, args.cpu, args.binary, parse_size(size), prec,
                                                        iters, log=log))
    if result.get("counts"):
        by_prec = {}
        for r in result["counts"]:
            by_prec.setdefault(r["precision"], []).append(r)
        result["fits"] = {p: fit_precision(rows, target[0] * target[1]) for p, rows in by_prec.items() if len(rows) >= 2}
    mca = find_tool(["llvm-mca-22", "llvm-mca"]) if args.llvm_mca is None else args.llvm_mca
    result["mca"] = [mca_extract(mca, s, c) for s in sorted(pathlib.Path(args.mca_dir).glob("*.s"))
                     for c in args.mcpus.split(",")]
    if result.get("fits"):
        result["boards"] = board_estimates(result["fits"], result["mca"])
    if args.json_out:
        pathlib.Path(args.json_out).write_text(json.dumps(result, indent=1))
    print(markdown(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
