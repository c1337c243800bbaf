"""Fuzzy sensory-motor controllers of Lee & Cho: rule bases, the 350-bit genome, exact fast
inference, the scikit-fuzzy oracle, a rule-set text format, the paper's fitness and plots.

A single-robot controller maps readings (8,) of sensors d0..d7 in [0, 1023] to commands
(2,) = (v0 LEFT wheel, v1 RIGHT wheel) in Khepera speed units [-10, 10]; a population
maps (N, 8) to (N, 2). scikit-fuzzy and matplotlib are imported only when used.

Public API:
    RuleBase, Rule, INPUT_TERMS, OUTPUT_TERMS          the rule base (paper section III)
    decode_genome, encode_genome, random_genome, GENOME_BITS   the 350-bit genome
    FuzzyController, FuzzyPopulation, NO_RULE         exact Mamdani inference, 1 or N robots
    to_skfuzzy, SkfuzzyController                     the scikit-fuzzy specification
    parse_rules, load_rules, save_rules, RuleSyntaxError, read_text   rule-set text
    load_rulebase, load_controller, rulesets, RULESETS_DIR   from names and files
    FitnessWeights, Evaluation, score, score_episode  the paper's fitness, eq. (18)
    plot_membership(rulebase, path)                   membership functions (Fig. 14)
The behaviour analysis of section VI is the subpackage `controllers.analysis`; its
command line is ``python -m controllers.analyze``.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .engine import NO_RULE, FuzzyController, FuzzyPopulation
from .fitness import Evaluation, FitnessWeights, score, score_episode
from .genome import GENOME_BITS, decode_genome, encode_genome, random_genome
from .loader import RULESETS_DIR, load_controller, load_rulebase, rulesets
from .rulebase import INPUT_TERMS, OUTPUT_TERMS, Rule, RuleBase
from .ruletext import RuleSyntaxError, load_rules, parse_rules, read_text, save_rules

if TYPE_CHECKING:
    from .skfuzzy_system import SkfuzzyController, to_skfuzzy

__all__ = [
    "GENOME_BITS", "INPUT_TERMS", "NO_RULE", "OUTPUT_TERMS", "RULESETS_DIR", "Evaluation",
    "FitnessWeights", "FuzzyController", "FuzzyPopulation", "Rule", "RuleBase",
    "RuleSyntaxError", "SkfuzzyController", "decode_genome", "encode_genome",
    "load_controller", "load_rulebase", "load_rules", "parse_rules", "plot_membership",
    "random_genome", "read_text", "rulesets", "save_rules", "score", "score_episode",
    "to_skfuzzy",
]

# scikit-fuzzy is slow to import: these load on first use.
_LAZY = {"to_skfuzzy": "skfuzzy_system", "SkfuzzyController": "skfuzzy_system"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module 'controllers' has no attribute {name!r}")


def plot_membership(rulebase: RuleBase, path: str | Path) -> Path:
    """Write a PNG of all membership functions (d0..d7, v0, v1), like the paper's Fig. 14."""
    from .plotting import plot_membership as _plot

    return _plot(rulebase, path)
