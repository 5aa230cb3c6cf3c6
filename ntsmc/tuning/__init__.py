"""Certified gain tuning: the Pareto front of gains that are both proven (the paper's conditions) and robust.

The package, one concept per module:

* `spec`: the tuning spec (TOML, see examples/tune.toml) and its strict parser;
* `search`: NSGA-II (pymoo) with the certificate and the robustness set as constraints, the runs stored in the
  campaign database (resumable), the front;
* `pick`: the rules that choose one front point (the knee, the best in one objective under bounds);
* `output`: the front as CSV, Parquet and JSON, the tuned config;
* `figures`: the front, the gains in parallel coordinates, the picked point's time responses.
"""

from ntsmc.tuning.pick import PickRule, parse_rule, pick
from ntsmc.tuning.search import Evaluation, TuneResult, evaluate_gain_sets, hypervolume, nondominated, tune
from ntsmc.tuning.spec import OBJECTIVES, Objective, TuneSpec, load_spec, parse_spec

__all__ = [
    "OBJECTIVES",
    "Evaluation",
    "Objective",
    "PickRule",
    "TuneResult",
    "TuneSpec",
    "evaluate_gain_sets",
    "hypervolume",
    "load_spec",
    "nondominated",
    "parse_rule",
    "parse_spec",
    "pick",
    "tune",
]
