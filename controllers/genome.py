"""The 350-bit genome of paper Fig. 8-10 (docs/model.md, "Genome"; docs/genome.md).

Bits 0-59: membership functions, 6 bits per variable in the order d0..d7, v0, v1: two
3-bit indices, most significant bit first, into the interior grid points k = 1..8 of
b^k = lo + k (hi - lo) / 9. The two are sorted; equal indices are made distinct by moving
the larger one up one point (down at the top, k = 8).

Bits 60-349: ten rules of 29 bits. Per input d0..d7: two term bits (VF 00, F 01, C 10,
VC 11) then a toggle bit (1 = the input is in the condition); then v0 and v1 two bits each
(BH 00, B 01, F 10, FH 11); then the active bit. An active rule with no condition is
ignored. Decoded rules keep their slot order.
"""

from __future__ import annotations

import numpy as np

from .rulebase import (
    INPUT_NAMES,
    INPUT_UNIVERSE,
    N_INPUTS,
    N_OUTPUTS,
    OUTPUT_NAMES,
    OUTPUT_UNIVERSE,
    Rule,
    RuleBase,
    grid_points,
    is_partition,
    partition_terms,
)

# Membership-function part: per variable (d0..d7, v0, v1) two breakpoint indices.
#: Bits of one breakpoint index (most significant first): values 0..7 mean grid k = 1..8.
BREAKPOINT_BITS = 3
#: Bits of one variable's membership functions: its two breakpoint indices.
MF_BITS = 2 * BREAKPOINT_BITS  # 6
N_VARIABLES = N_INPUTS + N_OUTPUTS
#: The first rule bit; bits 0..RULES_OFFSET-1 hold the membership functions.
RULES_OFFSET = MF_BITS * N_VARIABLES  # 60
#: Lowest and highest usable grid point k of b^k (eq. 4's strict inequalities).
GRID_FIRST, GRID_LAST = 1, 8

# One rule: per input a term code and a toggle bit, then the two output term codes,
# then the active bit. Offsets are from the rule's first bit.
#: Bits of a term code (VF/BH 00, F/B 01, C/F 10, VC/FH 11).
TERM_BITS = 2
#: Bits per input in a rule: its term code, then its toggle bit.
INPUT_FIELD_BITS = TERM_BITS + 1  # 3
#: Offset of an input's toggle bit within its field (1 = the input is in the condition).
TOGGLE_BIT = TERM_BITS  # 2
#: Offsets of the v0 and v1 term codes within a rule.
V0_OFFSET = INPUT_FIELD_BITS * N_INPUTS  # 24
V1_OFFSET = V0_OFFSET + TERM_BITS  # 26
#: Offset of the active bit (1 = the rule takes part in inference).
ACTIVE_BIT = V1_OFFSET + TERM_BITS  # 28
RULE_BITS = ACTIVE_BIT + 1  # 29
MAX_RULES = 10
GENOME_BITS = RULES_OFFSET + RULE_BITS * MAX_RULES  # 350


def rule_start(slot: int) -> int:
    """Genome position of the first bit of rule slot ``slot`` (0..9)."""
    return RULES_OFFSET + RULE_BITS * slot


def toggle_position(slot: int, input_index: int) -> int:
    """Genome position of input ``input_index``'s toggle bit in rule slot ``slot``."""
    return rule_start(slot) + INPUT_FIELD_BITS * input_index + TOGGLE_BIT

_INPUT_GRID = grid_points(*INPUT_UNIVERSE)
_OUTPUT_GRID = grid_points(*OUTPUT_UNIVERSE)


_BIT_TYPES = (bool, int, float, np.bool_, np.integer, np.floating)


def _as_bits(bits: object) -> np.ndarray:
    """Validate a genome: str of '0'/'1' or array-like of 0/1 (bool, int or float).

    Raises ValueError naming the first bad position and what was expected.
    """
    if isinstance(bits, str):
        bad = next((k for k, ch in enumerate(bits) if ch not in "01"), None)
        if bad is not None:
            raise ValueError(f"genome character {bad} is {bits[bad]!r}, expected '0' or '1'")
        arr = np.frombuffer(bits.encode("ascii"), dtype=np.uint8) - ord("0")
    else:
        try:
            arr = np.asarray(bits)
        except (ValueError, TypeError) as exc:  # ragged nesting, or an odd object
            raise ValueError(f"genome must be a string or a flat sequence of {GENOME_BITS} "
                             f"0/1 values: {exc}") from exc
    if arr.ndim != 1:
        raise ValueError(f"genome must be one-dimensional, got shape {arr.shape}")
    if arr.size != GENOME_BITS:
        raise ValueError(f"genome has {arr.size} bits, expected {GENOME_BITS}")
    if arr.dtype.kind not in "biuf":
        # strings, None, objects: numpy turns [0, 1, "x"] into strings throughout and
        # compares them as unequal to 0, so look at each element as it was given
        items = arr.tolist() if isinstance(bits, np.ndarray) else list(bits)
        for k, x in enumerate(items):
            if not isinstance(x, _BIT_TYPES) or x not in (0, 1):
                raise ValueError(f"genome bit {k} is {_shown(x)}, expected 0 or 1")
        arr = arr.astype(float)
    ok = (arr == 0) | (arr == 1)  # NaN is neither
    if not np.all(ok):
        k = int(np.flatnonzero(~ok)[0])
        raise ValueError(f"genome bit {k} is {arr[k].item()!r}, expected 0 or 1")
    return arr.astype(np.uint8)


def _shown(x: object) -> str:
    """A short repr for messages (an element could be a huge string or list)."""
    text = repr(x)
    return text if len(text) <= 40 else text[:37] + "..."


def _uint(bits: np.ndarray) -> int:
    """Unsigned integer of a bit slice, most significant bit first."""
    value = 0
    for b in bits:
        value = (value << 1) | int(b)
    return value


def decode_breakpoints(bits6: np.ndarray) -> tuple[int, int]:
    """Grid indices (k_a, k_b), 1 <= k_a < k_b <= 8, of one variable's 6 bits."""
    ka, kb = sorted((_uint(bits6[:BREAKPOINT_BITS]) + GRID_FIRST,
                     _uint(bits6[BREAKPOINT_BITS:MF_BITS]) + GRID_FIRST))
    if ka == kb:
        # a < b is strict in eq. (4); the top point cannot move up, so the pair moves down
        if kb < GRID_LAST:
            kb += 1
        else:
            ka -= 1
    return ka, kb


def decode_genome(bits: object) -> RuleBase:
    """Decode a 350-bit genome (str or array-like of 0/1) into a RuleBase.

    Raises ValueError naming the problem if the length is not 350 or a value is not 0/1
    (position and value: a string, None, NaN or 2 at bit k).
    Inactive rules and active rules without conditions are dropped.
    """
    g = _as_bits(bits)
    terms = []
    for v in range(N_VARIABLES):
        ka, kb = decode_breakpoints(g[MF_BITS * v: MF_BITS * (v + 1)])
        grid, (lo, hi) = (
            (_INPUT_GRID, INPUT_UNIVERSE) if v < N_INPUTS else (_OUTPUT_GRID, OUTPUT_UNIVERSE)
        )
        terms.append(partition_terms(lo, hi, grid[ka], grid[kb]))
    rules = []
    for slot in range(MAX_RULES):
        r = g[rule_start(slot): rule_start(slot) + RULE_BITS]
        if not r[ACTIVE_BIT]:
            continue
        fields = [INPUT_FIELD_BITS * i for i in range(N_INPUTS)]
        conds = [(i, _uint(r[f: f + TERM_BITS])) for i, f in enumerate(fields)
                 if r[f + TOGGLE_BIT]]
        if conds:
            rules.append(Rule(tuple(conds), (_uint(r[V0_OFFSET: V0_OFFSET + TERM_BITS]),
                                             _uint(r[V1_OFFSET: V1_OFFSET + TERM_BITS]))))
    return RuleBase(np.array(terms[:N_INPUTS]), np.array(terms[N_INPUTS:]), tuple(rules))


def _grid_index(value: float, grid: np.ndarray, where: str) -> int:
    hits = np.flatnonzero(grid[GRID_FIRST: GRID_LAST + 1] == value)
    if hits.size == 0:
        raise ValueError(
            f"{where} breakpoint {value!r} is not one of the genome grid points "
            f"b^{GRID_FIRST}..b^{GRID_LAST}"
        )
    return int(hits[0]) + GRID_FIRST


def _put_uint(out: np.ndarray, start: int, width: int, value: int) -> None:
    for k in range(width):
        out[start + k] = (value >> (width - 1 - k)) & 1


def encode_genome(rulebase: RuleBase) -> np.ndarray:
    """Encode a RuleBase as a 350-bit uint8 array; inverse of decode_genome.

    Raises ValueError if the rule base is not representable: membership functions not of
    the eq. (4) form with both breakpoints on the grid, or more than 10 rules. Unused bits
    (term bits of inputs not in a condition, empty slots) are 0.
    """
    out = np.zeros(GENOME_BITS, dtype=np.uint8)
    all_terms = list(rulebase.input_terms) + list(rulebase.output_terms)
    names = INPUT_NAMES + OUTPUT_NAMES
    for v, (terms, name) in enumerate(zip(all_terms, names, strict=True)):
        grid, (lo, hi) = (
            (_INPUT_GRID, INPUT_UNIVERSE) if v < N_INPUTS else (_OUTPUT_GRID, OUTPUT_UNIVERSE)
        )
        if not is_partition(terms, lo, hi):
            raise ValueError(f"{name} membership functions are not of the eq. (4) form")
        ka = _grid_index(float(terms[0, 2]), grid, name)
        kb = _grid_index(float(terms[3, 0]), grid, name)
        _put_uint(out, MF_BITS * v, BREAKPOINT_BITS, ka - GRID_FIRST)
        _put_uint(out, MF_BITS * v + BREAKPOINT_BITS, BREAKPOINT_BITS, kb - GRID_FIRST)
    if rulebase.n_rules > MAX_RULES:
        raise ValueError(f"{rulebase.n_rules} rules do not fit the genome's {MAX_RULES} slots")
    for slot, rule in enumerate(rulebase.rules):
        base = rule_start(slot)
        for i, t in rule.conditions:
            _put_uint(out, base + INPUT_FIELD_BITS * i, TERM_BITS, t)
            out[base + INPUT_FIELD_BITS * i + TOGGLE_BIT] = 1
        _put_uint(out, base + V0_OFFSET, TERM_BITS, rule.outputs[0])
        _put_uint(out, base + V1_OFFSET, TERM_BITS, rule.outputs[1])
        out[base + ACTIVE_BIT] = 1
    return out


def random_genome(rng: np.random.Generator | int | None = None,
                  n: int | None = None) -> np.ndarray:
    """Uniformly random genome(s): uint8 of shape (350,), or (n, 350) if n is given."""
    gen = np.random.default_rng(rng)
    shape = (GENOME_BITS,) if n is None else (n, GENOME_BITS)
    return gen.integers(0, 2, size=shape, dtype=np.uint8)


def genome_to_str(bits: object) -> str:
    """The genome as a string of 350 '0'/'1' characters (the genome file format)."""
    return "".join("1" if b else "0" for b in _as_bits(bits))
