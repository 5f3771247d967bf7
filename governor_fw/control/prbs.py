"""Binary M-sequence (PRBS) generator for the identification test (seed 001 ch. 2).

A Fibonacci linear-feedback shift register of n bits (uint32 register,
bits above n always 0) gives a maximum-length sequence of period
N = 2^n - 1 bits; each bit is held for ``clock`` ticks and emitted as
+amplitude (bit 1) or -amplitude (bit 0).  Over one period the sequence has
2^(n-1) ones and 2^(n-1) - 1 zeros (mean amplitude/N) and its periodic
autocorrelation is a^2 at lag 0 and -a^2/N at every other lag: what the
correlation analysis (COR) on the bench side relies on.

Register semantics (so the bench can regenerate the test signal exactly):
bit 0 of the register is the output; the feedback is bit 0 XOR the tap
bits; the register shifts right and the feedback enters at bit n-1:

    out = r & 1
    fb  = parity(r & TAP_MASK[n])          # TAP_MASK includes bit 0
    r   = (r >> 1) | (fb << (n - 1))

This is the recurrence of scipy.signal.max_len_seq with its default taps
(``_TAPS`` below is that table) and ``state[j]`` = bit j of the register's
initial value ``seed`` (1 .. 2^n - 1; scipy's default all-ones state is
seed = 2^n - 1).

C equivalent: ``typedef struct { uint32_t reg, mask, taps; uint16_t n;
uint32_t clock, tick; uint32_t bits, period; float amp, value; } prbs_t;``
with ``prbs_init`` / ``prbs_reset`` / ``prbs_step``; all state lives in the
record, the tick allocates nothing.  The C port: governor_fw/c/gfw_prbs.{h,c}.
"""

from __future__ import annotations

__all__ = ["PrbsState", "prbs_check", "prbs_init", "prbs_reset", "prbs_step", "prbs_copy", "prbs_period_bits",
           "REGISTER_MIN", "REGISTER_MAX"]

REGISTER_MIN = 3
REGISTER_MAX = 16
_U32 = 0xFFFFFFFF

# feedback taps per register length (bit numbers besides bit 0), the table of
# scipy.signal.max_len_seq for 3..16 bits (primitive polynomials)
_TAPS = {3: (2,), 4: (3,), 5: (3,), 6: (5,), 7: (6,), 8: (7, 6, 1), 9: (5,), 10: (7,),
         11: (9,), 12: (11, 10, 4), 13: (12, 11, 8), 14: (13, 12, 2), 15: (14,),
         16: (15, 13, 4)}


def _tap_mask(n: int) -> int:
    m = 1
    for t in _TAPS[n]:
        m |= 1 << t
    return m


def _parity32(x: int) -> int:
    """Parity of a uint32 (XOR folding, as the C port does it)."""
    x &= _U32
    x ^= x >> 16
    x ^= x >> 8
    x ^= x >> 4
    x ^= x >> 2
    x ^= x >> 1
    return x & 1


def prbs_period_bits(n: int) -> int:
    """Period of the M-sequence in bits, N = 2^n - 1."""
    return (1 << n) - 1


class PrbsState:
    """State record of one PRBS generator (see the module docstring)."""

    __slots__ = ("register_length", "mask", "tap_mask", "seed", "register", "clock_ticks",
                 "tick", "bits", "period_bits", "amplitude", "value")

    def __init__(self) -> None:
        self.register_length = REGISTER_MIN   # n
        self.mask = prbs_period_bits(REGISTER_MIN)
        self.tap_mask = _tap_mask(REGISTER_MIN)
        self.seed = 1                         # initial register, 1 .. 2^n - 1
        self.register = 1                     # uint32
        self.clock_ticks = 1                  # ticks per bit (>= 1)
        self.tick = 0                         # tick within the current bit
        self.bits = 0                         # bits emitted since the reset (uint32, wraps)
        self.period_bits = self.mask          # N
        self.amplitude = 0.0                  # a, pu
        self.value = 0.0                      # output of the last step, +-a


def prbs_check(register_length: int, clock_ticks: int, amplitude: float, seed: int) -> None:
    """The checks of :func:`prbs_init`, in its order, writing nothing (ValueError names the bad
    argument): register_length n in 3..16; clock_ticks >= 1 (ticks each bit is held);
    amplitude a finite >= 0 (pu of the signal it is added to); seed in 1 .. 2^n - 1."""
    if isinstance(register_length, bool) or not isinstance(register_length, int) \
            or not REGISTER_MIN <= register_length <= REGISTER_MAX:
        raise ValueError(f"prbs register_length: must be an integer {REGISTER_MIN}..{REGISTER_MAX}, "
                         f"got {register_length!r}")
    if isinstance(clock_ticks, bool) or not isinstance(clock_ticks, int) or clock_ticks < 1:
        raise ValueError(f"prbs clock_ticks: must be an integer >= 1, got {clock_ticks!r}")
    if not (isinstance(amplitude, (int, float)) and amplitude - amplitude == 0.0 and amplitude >= 0.0):
        raise ValueError(f"prbs amplitude: must be a finite number >= 0, got {amplitude!r}")
    mask = prbs_period_bits(register_length)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 1 <= seed <= mask:
        raise ValueError(f"prbs seed: must be an integer 1..{mask} (non-zero {register_length}-bit "
                         f"register), got {seed!r}")


def prbs_init(st: PrbsState, register_length: int, clock_ticks: int, amplitude: float,
              seed: int) -> None:
    """Configure ``st`` and reset it.  Call outside the tick: it validates first
    (:func:`prbs_check`, ValueError naming the bad argument; a refusal writes nothing)."""
    prbs_check(register_length, clock_ticks, amplitude, seed)
    mask = prbs_period_bits(register_length)
    st.register_length = register_length
    st.mask = mask
    st.tap_mask = _tap_mask(register_length)
    st.seed = seed
    st.clock_ticks = clock_ticks
    st.period_bits = mask
    st.amplitude = float(amplitude)
    prbs_reset(st)


def prbs_reset(st: PrbsState) -> None:
    """Back to the start of the sequence (register = seed, first bit next)."""
    st.register = st.seed & st.mask
    st.tick = 0
    st.bits = 0
    st.value = 0.0


def prbs_step(st: PrbsState) -> float:
    """One tick: the output +-amplitude (a new bit every ``clock_ticks`` ticks)."""
    if st.tick == 0:
        r = st.register
        out = r & 1
        fb = _parity32(r & st.tap_mask)
        st.register = ((r >> 1) | (fb << (st.register_length - 1))) & st.mask
        st.bits = (st.bits + 1) & _U32
        st.value = st.amplitude if out else -st.amplitude
    st.tick += 1
    if st.tick >= st.clock_ticks:
        st.tick = 0
    return st.value


def prbs_copy(dst: PrbsState, src: PrbsState) -> None:
    """dst takes src's configuration and is reset (field copy: no allocation, no validation)."""
    dst.register_length = src.register_length
    dst.mask = src.mask
    dst.tap_mask = src.tap_mask
    dst.seed = src.seed
    dst.clock_ticks = src.clock_ticks
    dst.period_bits = src.period_bits
    dst.amplitude = src.amplitude
    prbs_reset(dst)
