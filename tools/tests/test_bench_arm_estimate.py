"""The ARM estimate's pure parts: the qemu block-log counter, the fit, the
llvm-mca report and objdump readers (no qemu, no torch)."""

import pytest

from tools.bench import arm_estimate as A

#: A qemu `-d in_asm,exec,nochain` log: a 3-instruction block run once, a
#: 2-instruction loop block run three times, then the first block's host
#: address reused by a 4-instruction block (after a code-buffer flush) run twice.
LOG = b"""----------------
IN: _start
0x00400580:  d503201f  nop
0x00400584:  d280001d  movz     x29, #0
0x00400588:  d280001e  movz     x30, #0

Trace 0: 0x7fdd1802ef00 [0000000000001001/0000000000400580/00000001/00000200] _start
----------------
IN: main
0x004006f4:  91000673  add      x19, x19, #1
0x004006f8:  54ffff61  b.ne     #0x4006f4

Trace 0: 0x7fdd1802f100 [0000000000001001/00000000004006f4/00000001/00000200] main
Trace 0: 0x7fdd1802f100 [0000000000001001/00000000004006f4/00000001/00000200] main
Trace 0: 0x7fdd1802f100 [0000000000001001/00000000004006f4/00000001/00000200] main
----------------
IN: _ZN4core3ptr4read17h0123456789abcdefE
0x00401000:  d503201f  nop
0x00401004:  d503201f  nop
0x00401008:  d503201f  nop
0x0040100c:  d65f03c0  ret

Trace 0: 0x7fdd1802ef00 [0000000000001001/0000000000401000/00000001/00000200] _ZN4core3ptr4read17h0123456789abcdefE
Trace 0: 0x7fdd1802ef00 [0000000000001001/0000000000401000/00000001/00000200] _ZN4core3ptr4read17h0123456789abcdefE
"""
#: 3 x 1 + 2 x 3 + 4 x 2.
LOG_INSTRUCTIONS = 17


def test_counter_sums_block_sizes_over_executions():
    r = A.count_log([LOG])
    assert r["instructions"] == LOG_INSTRUCTIONS
    assert r["traces"] == 6 and r["blocks"] == 3 and r["unsized_traces"] == 0
    assert r["by_symbol"] == {"_start": 3, "main": 6, "_ZN4core3ptr4read17h0123456789abcdefE": 8}
    assert r["cpus"] == [0]


@pytest.mark.parametrize("piece", [1, 7, 64, 333])
def test_counter_does_not_depend_on_how_the_log_is_cut(piece):
    chunks = [LOG[i:i + piece] for i in range(0, len(LOG), piece)]
    assert A.count_log(chunks) == A.count_log([LOG])


def test_counter_counts_a_log_without_final_newline():
    assert A.count_log([LOG.rstrip(b"\n")])["instructions"] == LOG_INSTRUCTIONS


def test_trace_of_an_unknown_block_is_reported_not_counted():
    r = A.count_log([b"Trace 0: 0x1 [0/0000000000400000/0/0] x\n"])
    assert r["instructions"] == 0 and r["unsized_traces"] == 1


def test_fit_recovers_an_exact_line_and_its_residual():
    slope, icpt, resid = A.linear_fit([4096, 12288, 20480], [5e6 + 900 * x for x in (4096, 12288, 20480)])
    assert slope == pytest.approx(900) and icpt == pytest.approx(5e6) and resid < 1e-12
    _, _, resid = A.linear_fit([1, 2, 3], [1.0, 2.2, 3.0])
    assert resid > 0.01
    with pytest.raises(ValueError):
        A.linear_fit([1], [1.0])


def test_fit_extrapolates_parts_and_halves_the_iteration_into_extracts():
    rows = [{"pixels": p, "instructions_per_iteration": 2000.0 * p + 100,
             "parts_per_iteration": {"native conv3x3 (NEON)": 1000.0 * p, "matching (liftfeat-core)": 100.0}}
            for p in (10, 20, 30)]
    f = A.fit_precision(rows, 100)
    assert f["iteration_at_target"] == pytest.approx(200_100)
    assert f["extract_at_target"] == pytest.approx(100_000)
    assert f["extract_parts_at_target"] == {"native conv3x3 (NEON)": pytest.approx(50_000)}


def test_rust_symbols_are_demangled_and_sorted_into_parts():
    sym = "_ZN8liftfeat6native7conv3x37aarch649conv_neon17h0011223344556677E"
    assert A.demangle(sym) == "liftfeat::native::conv3x3::aarch64::conv_neon"
    assert A.part_of(A.demangle(sym)) == "native conv3x3 (NEON)"
    assert A.demangle("_ZN4core3fmt9Formatter3pad17h0011223344556677E") == "core::fmt::Formatter::pad"
    assert A.part_of("arm64simd_mmm_f32_8x8_gen") == "tract f32 matmul kernels (asm)"
    assert A.part_of("memcpy") == "libc, allocator, memcpy"
    assert A.demangle("main") == "main"


MCA = """
[0] Code Region - tile

Iterations:        100
Instructions:      2500
Total Cycles:      1250
Total uOps:        2600

Dispatch Width:    3
uOps Per Cycle:    2.08
IPC:               2.00
Block RThroughput: 12.0
"""


def test_mca_report_gives_cycles_per_iteration():
    (r,) = A.parse_mca(MCA)
    assert r["region"] == "tile"
    assert r["cycles_per_iteration"] == 12.5 and r["instructions_per_iteration"] == 25
    assert r["ipc"] == 2.0 and r["dispatch_width"] == 3


OBJDUMP = """
0000000000400700 <_ZN3foo4tile17h0011223344556677E>:
  400700:\t4f801020 \tfmla\tv0.4s, v1.4s, v0.s[0]
  400704:\t3cc10421 \tldr\tq1, [x1], #16
  400708:\tf1000442 \tsubs\tx2, x2, #0x1
  40070c:\t54ffffa1 \tb.ne\t400700 <_ZN3foo4tile17h0011223344556677E>  // b.any
  400710:\td65f03c0 \tret
"""


def test_objdump_loop_becomes_mca_input_with_a_local_label():
    funcs = A.objdump_functions(OBJDUMP, "foo::tile")
    (insns,) = funcs.values()
    assert A.loops(insns) == [(0, 3)]
    text = A.loop_asm(insns, 0, 3, "tile")
    assert "\tb.ne\t.Lloop" in text and "# LLVM-MCA-BEGIN tile" in text and "//" not in text
