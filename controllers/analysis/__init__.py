"""Behaviour analysis of paper section VI, for any controller: what the rules do in a run.

Public API:
    StateModel.from_trace(firing, commands, names, threshold, detail)   states, visits,
        transitions (Fig. 15, 18); MotionThresholds, MOTIONS, classify_motion, firing_sets,
        step_labels, trace_labels, rules_text, state_colours
    StateNames, StateNamesError     the user's names for states, from a small JSON file
    find_episodes(trace, EpisodeSettings()) -> list[BehaviourEpisode]   corridor passing,
        turning around, cornering (section VI A-C); KINDS
    knockout(world, rulebase, seeds, steps, ...) -> list[KnockoutRow]   each rule removed
        in turn (Fig. 25); drop_rule, knockout_markdown, knockout_dicts
    Analysis, report_markdown       report.md of ``python -m controllers.analyze``
The figures (matplotlib) are in `controllers.analysis.figures`, imported on demand.
"""

from .episodes import KINDS, BehaviourEpisode, EpisodeSettings, find_episodes
from .knockout import KnockoutRow, drop_rule, knockout, knockout_dicts, knockout_markdown
from .report import Analysis, report_markdown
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
    "KINDS", "MOTIONS", "Analysis", "BehaviourEpisode", "EpisodeSettings", "KnockoutRow",
    "MotionThresholds", "StateModel", "StateNames", "StateNamesError", "classify_motion",
    "drop_rule", "find_episodes", "firing_sets", "knockout", "knockout_dicts",
    "knockout_markdown", "report_markdown", "rules_text", "state_colours", "step_labels",
    "trace_labels",
]
