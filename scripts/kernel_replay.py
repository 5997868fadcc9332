#!/usr/bin/env python3
"""Writes an assembly file and a C driver that replay one kernel's block loop (as `kernel_asm.sh LOOP_OUT=`
extracts it) outside Rust, with variants that take parts of it away, next to synthetic loops of the same
instruction counts. Used by scripts/kernel_replay.sh, which builds and runs them.

    kernel_replay.py LOOP_FILE OUT_DIR

Variants (one function each):
  kernel          the loop as compiled, its constants read from a table (one slot per memory operand)
  no_stores       the loop without its vector stores
  stores_only     its stores, loads and loop control, without its arithmetic
  reg_constants   the loop with every broadcast memory operand replaced by a register the loop never writes
  two_source      the loop with every FMA of three register sources replaced by a multiplication of its first
                  two operands into the same destination (one register read less, one dependence less)
  muls            as many independent multiplications as the loop has arithmetic (2 register sources each)
  muls_stores     those multiplications with the loop's number of stores spread evenly among them
"""
import re
import sys

from asm_clock import C_NOW, C_READ_CLOCK, clock_asm

loop_file, out_dir = sys.argv[1], sys.argv[2]
lines = [l.strip() for l in open(loop_file) if l.strip()]
wide = "zmm" if any("%zmm" in l for l in lines) else "ymm"

VEC = re.compile(r"%[xyz]mm(\d+)")


def is_store(l):
    return re.match(r"vmov\S*\s+%[xyz]mm\d+,.*\(", l) is not None


def is_vector(l):
    return l.startswith("v")


def is_arith(l):
    return is_vector(l) and not l.startswith("vmov") and not l.startswith("vbroadcast")


# loop control: `dec %c` (a counter, set to the block count) or `cmp %a, %b` (an index stepped by
# `add $step, %a` and a limit, set to the block count times the step)
counters = [m.group(1) for l in lines for m in [re.match(r"dec\s+%(\w+)$", l)] if m]
compares = [m.groups() for l in lines for m in [re.match(r"cmp\s+%(\w+),%(\w+)$", l)] if m]
steps = {m.group(2): int(m.group(1), 0) for l in lines for m in [re.match(r"add\s+\$(\w+),%(\w+)$", l)] if m}
if len(counters) == 1 and not compares:
    control = {counters[0]: None}
elif len(compares) == 1 and not counters:
    a, b = compares[0]
    idx, limit = (a, b) if a in steps else (b, a)
    if idx not in steps:
        sys.exit(f"{loop_file}: neither register of the loop's compare is stepped")
    control = {idx: 0, limit: steps[idx]}
else:
    sys.exit(f"{loop_file}: expected one `dec %reg` or one `cmp %reg,%reg` as loop control")


def wide_gpr(r):
    """The 64-bit name of a general register (`esi` -> `rsi`, `r8d` -> `r8`)."""
    if r.startswith("e"):
        return "r" + r[1:]
    return re.sub(r"^(r\d+)[dwb]$", r"\1", r)


gprs = sorted(
    {wide_gpr(r) for l in lines for r in re.findall(r"%(r\w+|e\w+)", l)} - {"rip", "rsp"} - set(control)
)
# registers used as index (second register of a memory operand) start at 0, the others at a region each
index = sorted({m for l in lines for m in re.findall(r"\(%\w+,%(\w+)", l)} - set(control))
bases = [r for r in gprs if r not in index]
# the replay's own registers: calls, memory, constant table, from those the loop leaves alone
free = [r for r in ["r8", "r9", "r10", "r11", "r12", "r13", "r14", "r15", "rax", "rbx", "rcx", "rdx", "rsi", "rdi", "rbp"]
        if r not in set(gprs) | set(control)]
if len(free) < 3:
    sys.exit(f"{loop_file}: the loop leaves fewer than three registers for the replay")
CALLS, MEM, CST = free[:3]
written = set()
for l in lines:
    if is_vector(l) and not is_store(l):
        regs = VEC.findall(l)
        if regs:
            written.add(int(regs[-1]))
spare = [r for r in range(32) if r not in written]
n_arith = sum(is_arith(l) for l in lines)
n_store = sum(is_store(l) for l in lines)

slot = iter(range(1 << 30))


def constant(_operand):
    """The next slot of the constant table (one per memory operand; the values do not change the timing)."""
    return f"{(next(slot) % 1024) * 4}(%{CST})"


def body(variant):
    out = []
    for l in lines:
        if not is_vector(l):
            out.append(l)  # loop control (its `dec` or `cmp` sets the flags of the branch)
            continue
        if variant == "no_stores" and is_store(l):
            continue
        if variant == "stores_only" and is_arith(l):
            continue
        if variant == "two_source" and re.match(r"vf\S+\s+%[xyz]mm\d+,%[xyz]mm\d+,%[xyz]mm\d+$", l):
            l = re.sub(r"^vf\S+", "vmulps", l)  # same registers, no third source
        if variant == "reg_constants" and "(%rip)" in l and spare:
            l = re.sub(r"-?(0x[0-9a-f]+|\d+)\(%rip\)\{1to\d+\}", f"%{wide}{spare[0]}", l)
        l = re.sub(r"-?(0x[0-9a-f]+|\d+)\(%rip\)", constant, l)
        out.append(l)
    return out


def synthetic(with_stores):
    out, st = [], 0
    for i in range(n_arith):
        out.append(f"vmulps %{wide}30, %{wide}31, %{wide}{i % 20}")
        while with_stores and st < n_store and st * n_arith <= i * n_store:
            out.append(f"vmovaps %{wide}{20 + st % 8}, {st * 64}(%{bases[0]})")
            st += 1
    if None in control.values():
        out.append(f"dec %{next(iter(control))}")
    else:
        idx, limit = control
        out += [f"add ${control[limit]}, %{idx}", f"cmp %{idx}, %{limit}"]
    return out


variants = {
    "kernel": body("kernel"),
    "no_stores": body("no_stores"),
    "stores_only": body("stores_only"),
    "reg_constants": body("reg_constants"),
    "two_source": body("two_source"),
    "muls": synthetic(False),
    "muls_stores": synthetic(True),
}

BLOCKS = 4  # blocks per call, as the bench's 64 directions of 16 lanes
asm = [".text"]
for name, ins in variants.items():
    asm += [
        f".globl replay_{name}",
        f"replay_{name}:",
        # rdi = calls, rsi = memory (bases in 128 KiB regions), rdx = constant table
        "push %rbx", "push %rbp", "push %r12", "push %r13", "push %r14", "push %r15",
        "push %rdi", "push %rsi", "push %rdx", f"pop %{CST}", f"pop %{MEM}", f"pop %{CALLS}",
        f"vbroadcastss (%{CST}), %{wide}0",
    ]
    asm += [f"vmovaps %{wide}0, %{wide}{i}" for i in range(1, 32)]
    asm += ["1:"]
    for k, r in enumerate(bases):
        asm.append(f"lea {k * 131072 + 65536}(%{MEM}), %{r}")
    for r in index:
        asm.append(f"xor %{r}, %{r}")
    for r, v in control.items():
        asm.append(f"xor %{r}, %{r}" if v == 0 else f"mov ${BLOCKS if v is None else BLOCKS * v}, %{r}")
    asm += [".p2align 6", "2:"]
    asm += ins
    asm += ["jne 2b", f"dec %{CALLS}", "jne 1b", "vzeroupper",
            "pop %r15", "pop %r14", "pop %r13", "pop %r12", "pop %rbp", "pop %rbx", "ret"]
asm += clock_asm(wide) + ['.section .note.GNU-stack,"",@progbits']
open(f"{out_dir}/replay.S", "w").write("\n".join(asm) + "\n")

decls = "\n".join(f"void replay_{n}(uint64_t, float *, float *);" for n in variants)
names = list(variants)
table = ", ".join(f"replay_{n}" for n in names)
labels = ", ".join(f'"{n}"' for n in names)
open(f"{out_dir}/replay.c", "w").write(f"""// generated by scripts/kernel_replay.py from {loop_file}
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
{decls}
void replay_clock(uint64_t);
{C_NOW}
static double time_it(void (*f)(uint64_t, float *, float *), float *mem, float *cst) {{
    const uint64_t calls = 200000;
    double best = 1e300;
    for (int r = 0; r < 5; r++) {{ double t0 = now(); f(calls, mem, cst); double t = now() - t0; if (t < best) best = t; }}
    return best / (calls * {BLOCKS}.0); // ns per block
}}
static void report(const char *name, double ns, double ghz, int arith, int stores) {{
    double cyc = ns * ghz, floor = arith / 2.0 > stores ? arith / 2.0 : stores;
    printf("| %s | %.2f | %.1f | %.2f |\\n", name, ns, cyc, cyc / floor);
}}
int main(void) {{
    float *mem = aligned_alloc(4096, 1 << 20), *cst = aligned_alloc(64, 4096 * 4);
    for (int i = 0; i < (1 << 18); i++) mem[i] = 0.5f + (i % 13) * 0.01f;
    for (int i = 0; i < 4096; i++) cst[i] = 0.9f + (i % 7) * 0.03f;
    void (*fs[])(uint64_t, float *, float *) = {{ {table} }};
    const char *names[] = {{ {labels} }};
    enum {{ N = sizeof fs / sizeof fs[0] }};
    double best[N], ghz = 0;
    for (int k = 0; k < N; k++) best[k] = 1e300;
    // 5 passes over every variant, each keeping its minimum, and the highest clock reading of the run (this
    // VM shares its cores: a disturbed pass costs a pass, not the figure)
    for (int pass = 0; pass < 5; pass++) {{
        {C_READ_CLOCK}
        for (int k = 0; k < N; k++) {{ double t = time_it(fs[k], mem, cst); if (t < best[k]) best[k] = t; }}
    }}
    printf("loop of {len(lines)} instructions: {n_arith} arithmetic, {n_store} stores; {BLOCKS} blocks per call; clock under {wide} FMAs %.2f GHz; 5 passes, each figure the minimum\\n\\n", ghz);
    printf("| variant | ns / block | cycles / block | x floor (max(arith / 2, stores)) |\\n|---|---|---|---|\\n");
    for (int k = 0; k < N; k++) report(names[k], best[k], ghz, {n_arith}, {n_store});
    return 0;
}}
""")
