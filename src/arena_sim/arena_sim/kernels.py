"""Optional compiled kernels (numba) of the world's hot loops, bit-identical to the numpy code.

``load()`` returns the kernels, or None where numba is missing or ``DPSO_NUMBA=0``; callers
then run the numpy code; ``worth()`` says whether a simulation is long enough to pay for
loading them. Each kernel performs the same IEEE operations in the same order as
its numpy twin (sensors.IrModel.distances / readings), leaves sin and cos to numpy (libm and
numpy's SIMD versions may differ in the last bit) and is compiled without fast-math, so both
give the same numbers (tests/test_kernels.py). The kernels are kernels_numba.py; their compiled
code is cached next to it.
"""
import os

_loaded = None
# What loading the kernels costs a process (numba and the cached machine code: 0.7 to 0.8 s of
# CPU measured here, most of it numba's own initialisation at the first call), against what
# they save a simulation: about 150 us per control step whatever its size (the numpy code's
# per-call overhead: 175 us for one 10-robot arena) and 0.4 us per robot and step stepped
# together (a batch's arithmetic).
LOAD_SECONDS = 1.0
SAVED_PER_STEP = 150e-6
SAVED_PER_ROBOT_STEP = 0.4e-6


def worth(steps: float, robots: int) -> bool:
    """Whether a simulation of `steps` control steps of `robots` robots stepped together (arenas
    x robots each) should use the kernels: they are loaded already, or it is long enough to pay
    for loading them (one 10-robot run of 7 iterations or more; DPSO_NUMBA=1: always, =0:
    never)."""
    saved = steps * (SAVED_PER_STEP + robots * SAVED_PER_ROBOT_STEP)
    return os.environ.get('DPSO_NUMBA') == '1' or bool(_loaded) or saved >= LOAD_SECONDS


def load():
    """The kernels module namespace (a dict of functions), or None."""
    global _loaded
    if _loaded is None:
        _loaded = _compile() if os.environ.get('DPSO_NUMBA', '1') != '0' else False
    return _loaded or None


class BackgroundLoad:
    """The kernels loaded off the caller's thread for `world` (world.Arenas): a daemon thread
    imports numba and loads every kernel's machine code by stepping a private twin of the world
    (the same call signatures), while the caller goes on with the numpy code; poll() switches
    the world to the kernels once they are ready (same numbers: the switch changes none) and
    returns whether it did. The thread holds the GIL for part of its 0.5 to 0.75 s of CPU."""

    def __init__(self, world):
        import threading
        self.world, self.ok = world, None
        self.thread = threading.Thread(target=self._load, name='kernels', daemon=True)
        self.thread.start()

    def _load(self):
        import numpy as np
        from .world import Arenas
        try:
            if load() is not None:
                twin = Arenas(self.world.cfg, [np.random.default_rng(0)], compiled=True)
                for _ in range(2):
                    twin.step(np.zeros((1, twin.n, 2)))
                    twin.ir_readings()
        except Exception:  # noqa: BLE001 - the numpy code goes on
            self.ok = False

    def poll(self):
        """None while loading; then True (the world steps with them) or False (it does not)."""
        if self.ok is None and not self.thread.is_alive():
            self.ok = self.ok is not False and self.world.use_kernels()
        return self.ok


def _compile():
    try:
        from .kernels_numba import KERNELS
    except ImportError:
        return False
    return dict(KERNELS)
