"""Behaviour analysis of paper section VI, for any controller: what the rules do in a run.

Public API:
    StateModel.from_trace(firing, commands, names, threshold, detail)   states, visits,
        transitions (Fig. 15, 18); MotionThresholds, MOTIONS, classify_motion, firing_sets,
        step_labels, trace_labels, rules_text, state_colours
    StateNames, StateNamesError     the user's names for states, from a small JSON file
    find_segments(trace, SegmentSettings()) -> list[BehaviourSegment]   corridor passing,
        turning around, cornering (section VI A-C); KINDS
    knockout(world, rulebase, seeds, steps, ...) -> list[KnockoutRow]   each rule removed
        in turn (Fig. 25); drop_rule, knockout_markdown, knockout_dicts
    Analysis, report_markdown       report.md of ``python -m controllers.analyze``
    rule_alone_speeds(rulebase, rule, alphas), rule_thresholds -> RuleThresholds   the
        wheels when one rule fires alone at activation alpha (paper section VI-A)
The figures (matplotlib) are in `controllers.analysis.figures`, imported on demand.
Modules of the paper's own analyses: `controllers.analysis.section6` (the numbers of
section VI, measured on one run), `controllers.analysis.section6_segments` (its Figs.
16-25 as Markdown, for docs/section6.md; imports matplotlib) and
`controllers.analysis.table2` (recovering Table II's membership functions,
docs/table2.md).
"""

from .knockout import KnockoutRow, drop_rule, knockout, knockout_dicts, knockout_markdown
from .report import Analysis, report_markdown
from .section6 import RuleThresholds, rule_alone_speeds, rule_thresholds
from .segments import KINDS, BehaviourSegment, SegmentSettings, find_segments
from .state_model import (
    MotionThresholds,
    StateModel,
    classify_motion,
    firing_sets,
    rules_text,
    state_colours,
    step_labels,
    trace_labels,
)
from .statenames import MOTIONS, StateNames, StateNamesError

__all__ = [
    "KINDS", "MOTIONS", "Analysis", "BehaviourSegment", "KnockoutRow",
    "MotionThresholds", "RuleThresholds", "SegmentSettings", "StateModel", "StateNames",
    "StateNamesError", "classify_motion", "drop_rule", "find_segments", "firing_sets",
    "knockout", "knockout_dicts", "knockout_markdown", "report_markdown",
    "rule_alone_speeds", "rule_thresholds", "rules_text", "state_colours",
    "step_labels", "trace_labels",
]
