"""Warp's start-up line about a missing NVIDIA driver is dropped; anything else on fd 2 is passed on."""
import os
import subprocess
import sys

from psag.sim.init import NO_DRIVER, _native_stderr_without


def test_the_no_driver_line_is_dropped_and_other_native_lines_pass(capfd):
    with _native_stderr_without(NO_DRIVER):
        os.write(2, f"Warp CUDA warning: {NO_DRIVER}. GPU execution will not be available.\n".encode())
        os.write(2, b"Warp CUDA error: something a user must see\n")
        print("python stderr too", file=sys.stderr)
    err = capfd.readouterr().err
    assert NO_DRIVER not in err
    assert "Warp CUDA error: something a user must see\n" in err and "python stderr too\n" in err


def test_starting_warp_prints_nothing_on_a_cpu_run():
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    out = subprocess.run([sys.executable, "-c", "from psag.sim.init import ensure_warp; ensure_warp()"],
                         cwd=root, env={**os.environ, "PYTHONPATH": root}, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert NO_DRIVER not in out.stderr and out.stdout == ""
