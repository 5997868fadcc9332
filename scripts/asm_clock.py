"""The clock reading shared by scripts/kernel_replay.py and scripts/store_probe.py: an assembly function
`replay_clock(iterations)` of 64 dependent integer steps (1 cycle each) beside 64 independent vector FMAs per
iteration, and the C that turns its time into GHz (the highest of 9 readings)."""


def clock_asm(wide):
    """The lines of `replay_clock`, its FMAs on `wide` ("zmm" or "ymm") registers."""
    asm = [".globl replay_clock", "replay_clock:", "mov $1, %rax", "mov $12345, %rcx",
           f"vxorps %{wide}8, %{wide}8, %{wide}8", "3:"]
    for _ in range(8):
        asm += ["rol $1, %rax", "add %rcx, %rax"] * 4
        asm += [f"vfmadd231ps %{wide}8, %{wide}8, %{wide}{i}" for i in range(8)]
    return asm + ["dec %rdi", "jne 3b", "vzeroupper", "ret"]


# C: `now()` in ns, and a statement raising `ghz` to the highest of 9 clock readings
C_NOW = ("static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); "
         "return t.tv_sec * 1e9 + t.tv_nsec; }")
C_READ_CLOCK = ("for (int r = 0; r < 9; r++) { double t0 = now(); replay_clock(2000000); "
                "double g = 64.0 * 2000000 / (now() - t0); if (g > ghz) ghz = g; }")
