"""The thesis's short-contact filter (sect. 4.1.2, fig. 4.1), streaming and vectorised.

The thesis loop, for every time step ``t_i``: take the window ``[a, b] = [t_i - t_v, t_i - t_v +
c_t]``; if the contact function is 0 at both borders, set it to 0 everywhere inside ``(a, b)``.
It works in place, so a border can be a sample an earlier window has just zeroed.

Linear-time form. Window ``a`` fires iff ``C[a]`` (current value) and ``C[a + c]`` (original
value: no earlier window reaches it) are 0. Call ``a`` a *candidate* if ``C_orig[a + c] == 0``
and a *seed* if also ``C_orig[a] == 0``. A seed always fires; a candidate that is not a seed
fires iff its previous candidate fired and lies fewer than ``c`` samples back (only a fired
window ``a' in (a - c, a)`` can have zeroed ``C[a]``, and every candidate between ``a'`` and
``a`` would have fired too). So along the candidates, split where the gap is ``>= c``, a
candidate fires iff a seed precedes it within its group: cumulative sums. Sample ``j`` ends 0
iff it was 0 or a fired window ``a`` has ``a < j < a + c``.

:class:`ShortContactFilter` runs this chunk by chunk with the carried state (last candidate,
whether it fired, last fired window): the window at ``t_i`` needs samples up to ``t_i -
t_v + c_t <= t_i``, and sample ``j`` is final once window ``j - 1`` is done, so the output
lags the input by ``t_v - 1`` samples. Any chunking gives the same output.
"""

from __future__ import annotations

import numpy as np

from rimless._typing import ArrayLike, BoolArray, IntArray, UInt8Array

__all__ = ["ShortContactFilter", "short_contact_filter"]

_NEVER = -(2**62)


class ShortContactFilter:
    """Streaming short-contact filter over the columns of 2-D chunks (time along axis 0).

    Args:
        contact_threshold_samples: ``c_t``, samples: runs of contact detections strictly
            inside a window of this width, bounded by non-contacts, are removed (>= 1).
        verification_samples: ``t_v``, samples (>= ``c_t``; default ``c_t``): how far behind
            the newest sample the window is checked. The output lags by ``t_v - 1`` samples.

    ``process(chunk)`` returns one row per input row: row ``i`` is the final value of sample
    ``i - delay_samples`` (0 before there is one); :meth:`flush` returns the last
    ``delay_samples`` samples at the end of the data.
    """

    def __init__(
        self, *, contact_threshold_samples: int, verification_samples: int | None = None
    ) -> None:
        c = int(contact_threshold_samples)
        v = c if verification_samples is None else int(verification_samples)
        if c < 1:
            raise ValueError(f"contact_threshold_samples must be >= 1, got {c}")
        if v < c:
            raise ValueError(f"verification_samples ({v}) must be >= contact_threshold ({c})")
        self.c = c
        self.v = v
        self.delay_samples = v - 1
        self.reset()

    def reset(self) -> None:
        """Start over."""
        self._n_seen = 0
        self._buf: BoolArray | None = None  # original values from sample _next_a on
        self._next_a = 0  # next window to check
        self._next_emit = 0
        self._last_cand: IntArray | None = None
        self._last_cand_fired: BoolArray | None = None
        self._last_fired: IntArray | None = None

    def _init(self, channels: tuple[int, ...]) -> None:
        self._buf = np.zeros((0, *channels), dtype=bool)
        self._last_cand = np.full(channels, _NEVER, dtype=np.int64)
        self._last_cand_fired = np.zeros(channels, dtype=bool)
        self._last_fired = np.full(channels, _NEVER, dtype=np.int64)

    def process(self, chunk: ArrayLike) -> UInt8Array:
        """Filter the next samples (0/1, time along axis 0); one output row per input row."""
        x = np.asarray(chunk) != 0
        if x.ndim == 0:
            raise ValueError("chunk must have a time axis")
        if self._buf is None:
            self._init(x.shape[1:])
        assert self._buf is not None
        m = x.shape[0]
        ext = np.concatenate([self._buf, x], axis=0)
        ext_start = self._next_a
        n_new = self._n_seen + m
        a_hi = n_new - 1 - self.v  # last window to check now
        emit_hi = n_new - self.v  # last sample final now
        out = np.zeros(x.shape, dtype=np.uint8)
        if emit_hi >= self._next_emit:
            emitted = self._run(ext, ext_start, a_hi, emit_hi)
            # row of arrival i holds sample i - delay; sample j arrives at row j + delay.
            first_row = self._next_emit + self.delay_samples - self._n_seen
            out[first_row : first_row + emitted.shape[0]] = emitted
            self._next_emit = emit_hi + 1
        self._next_a = max(a_hi + 1, 0)
        self._buf = ext[self._next_a - ext_start :].copy()
        self._n_seen = n_new
        return out

    def flush(self) -> UInt8Array:
        """The samples not yet final at the end of the data (no later windows are checked)."""
        if self._buf is None:
            return np.zeros((0,), dtype=np.uint8)
        last = self._n_seen - 1
        emitted = self._run(self._buf, self._next_a, self._next_a - 1, last)
        self._next_emit = last + 1
        return emitted

    def _run(self, ext: BoolArray, ext_start: int, a_hi: int, emit_hi: int) -> UInt8Array:
        """Check windows ``_next_a..a_hi``; return samples ``_next_emit..emit_hi``."""
        assert self._last_cand is not None
        assert self._last_cand_fired is not None
        assert self._last_fired is not None
        a_lo = self._next_a
        c = self.c
        j = np.arange(self._next_emit, emit_hi + 1)
        orig = ext[j - ext_start]
        out = np.empty(orig.shape, dtype=np.uint8)
        width = int(np.prod(ext.shape[1:], dtype=np.int64))
        flat_orig = orig.reshape(orig.shape[0], width)
        flat_out = out.reshape(out.shape[0], width)  # type: ignore[misc]
        last_cand = self._last_cand.reshape(-1)
        last_cand_fired = self._last_cand_fired.reshape(-1)
        last_fired = self._last_fired.reshape(-1)
        ext2 = ext.reshape(ext.shape[0], width)
        a = np.arange(a_lo, a_hi + 1)
        for ch in range(flat_orig.shape[1]):
            if a.size:
                zero_a = ~ext2[a - ext_start, ch]
                zero_b = ~ext2[a + c - ext_start, ch]
                cand = a[zero_b]
                seed = zero_a[zero_b]
            else:
                cand = a
                seed = np.zeros(0, dtype=bool)
            if cand.size:
                prev = np.concatenate([[last_cand[ch]], cand[:-1]])
                link = np.concatenate([[False], (cand - prev) < c])
                seed_ext = np.concatenate([[last_cand_fired[ch]], seed])
                group = np.cumsum(~link) - 1
                cs = np.cumsum(seed_ext)
                starts = np.flatnonzero(~link)
                base = cs[starts] - seed_ext[starts]
                fired_ext = (cs - base[group]) > 0
                fired = fired_ext[1:]
                last_cand[ch] = cand[-1]
                last_cand_fired[ch] = fired[-1]
                fired_at = cand[fired]
            else:
                fired_at = cand
            # last fired window at or before j - 1, for each emitted sample j: a running
            # maximum over the fired windows marked at their index (fired_at <= j[-1] - 1)
            base = int(j[0]) - 1 if j.size else 0
            earlier = fired_at[fired_at < base]
            start = max(int(last_fired[ch]), int(earlier[-1]) if earlier.size else _NEVER)
            marks = np.full(j.shape, _NEVER, dtype=np.int64)
            inside = fired_at[fired_at >= base]
            marks[inside - base] = inside
            lf = np.maximum(np.maximum.accumulate(marks), start) if j.size else marks
            zeroed = lf >= j - c + 1
            flat_out[:, ch] = flat_orig[:, ch] & ~zeroed
            if fired_at.size:
                last_fired[ch] = fired_at[-1]
        return out


def _window_or(ext: BoolArray, width: int, count: int) -> BoolArray:
    """``out[i] = ext[i] | ... | ext[i + width - 1]`` for ``i < count`` (``ext`` has at least
    ``count + width - 1`` rows), by doubling: about ``2 log2(width)`` passes."""
    if width < 1:
        return np.zeros((count, *ext.shape[1:]), dtype=bool)
    powers = [ext]  # powers[k][i] = ext[i] | ... | ext[i + 2**k - 1]
    p = 1
    while 2 * p <= width:
        prev = powers[-1]
        powers.append(prev[:-p] | prev[p:])
        p *= 2
    out: BoolArray | None = None
    offset = 0
    for k in range(len(powers) - 1, -1, -1):
        if width & (1 << k):
            part = powers[k][offset : offset + count]
            out = part.copy() if out is None else np.bitwise_or(out, part, out=out)
            offset += 1 << k
    assert out is not None
    return out


_BLOCK_ROWS = 16384  # rows per pass of short_contact_filter: its temporaries stay in cache


def short_contact_filter(
    contact: ArrayLike,
    *,
    contact_threshold_samples: int,
    verification_samples: int | None = None,
    block_rows: int = _BLOCK_ROWS,
) -> UInt8Array:
    """The thesis's short-contact filter over a whole array (time along axis 0), linear time.

    Equal to running the thesis loop (module docstring) for every sample of the array, and to
    :class:`ShortContactFilter` fed the array whole and flushed; computed with array passes
    over all columns at once, ``block_rows`` rows at a time (any value gives the same
    result; the passes' temporaries are that long, carried over between blocks: the last
    ``c_t - 1`` candidates and fired windows, and the parity of the running maximum below).
    A candidate window starts a new group where no candidate lies fewer than ``c_t`` samples
    back; group starts and seeds are marked ``2 (a + 1)`` and ``2 (a + 1) + 1`` (a seed that
    starts a group: the latter; ``a`` counted from the block's first row, every earlier mark
    being below the block's), so that along a column the running maximum of the marks is odd
    exactly where the last seed is no older than the last group start: there a candidate
    fires. Sample ``j`` is zeroed iff a window fired in ``(j - c_t, j)``.
    """
    x = np.asarray(contact)
    f = ShortContactFilter(
        contact_threshold_samples=contact_threshold_samples,
        verification_samples=verification_samples,
    )
    if x.ndim == 0:
        raise ValueError("chunk must have a time axis")
    if block_rows < 1:
        raise ValueError(f"block_rows must be >= 1, got {block_rows}")
    c, v = f.c, f.v
    n = x.shape[0]
    n_win = n - v  # windows a = 0 .. n - 1 - v are checked
    if n_win <= 0 or x.size == 0:
        return np.asarray(x != 0, dtype=np.uint8)
    flat = x.reshape(n, -1)  # (time, channels)
    k = flat.shape[1]
    h = c - 1  # rows back that a group start and a zeroed sample look at
    rows = min(block_rows, n)
    # marks within a block: 2 (i + 1) (+ 1 for a seed) at the block's row i, every column
    ramp = np.repeat(np.arange(2, 2 * rows + 2, 2, dtype=np.int64), k).reshape(rows, k)
    ramp = ramp.astype(np.int32) if 2 * rows + 3 < 2**31 else ramp
    keep = np.empty((n, k), dtype=bool)
    prev_cand = np.zeros((h, k), dtype=bool)  # candidates a0 - h .. a0 - 1 (none before 0)
    prev_fired = np.zeros((h, k), dtype=bool)
    odd = np.zeros(k, dtype=ramp.dtype)  # parity of the running maximum so far (0: none)
    for a0 in range(0, n, block_rows):
        a1 = min(n, a0 + block_rows)
        w1 = min(a1, n_win)  # windows of this block: a0 .. w1 - 1
        fired = np.zeros((a1 - a0, k), dtype=bool)
        if w1 > a0:
            m = w1 - a0
            cand = flat[a0 + c : w1 + c] == 0  # C_orig[a + c] == 0
            seed = cand & (flat[a0:w1] == 0)  # ... and C_orig[a] == 0
            ext = np.concatenate([prev_cand, cand])
            event = cand & ~_window_or(ext, h, m)  # group starts
            event |= seed
            marks = np.multiply(ramp[:m], event, dtype=ramp.dtype)
            marks += seed
            # an earlier block's marks are below every mark here, so only their parity
            # carries over: it enters as the first row's floor
            np.maximum(marks[0], odd, out=marks[0])
            np.maximum.accumulate(marks, axis=0, out=marks)
            np.bitwise_and(marks, 1, out=marks)
            odd = marks[-1].copy()
            np.logical_and(marks, cand, out=fired[:m])
            prev_cand = ext[ext.shape[0] - h :]
        extf = np.concatenate([prev_fired, fired])
        zeroed = _window_or(extf, h, a1 - a0)  # a window fired in (j - c, j)
        np.logical_and(~zeroed, flat[a0:a1] != 0, out=keep[a0:a1])
        prev_fired = extf[extf.shape[0] - h :]
    return keep.reshape(x.shape).view(np.uint8)
