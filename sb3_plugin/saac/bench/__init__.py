"""``saac.bench``: the paper's evaluation protocol as a tool (section 5.2, Tables 2-3, Fig. 2-5).

    python -m saac.bench run --env saac/CueRecall-v0 --models A3C-LSTM,SA3C,NN-A3C --results results/demo
    python -m saac.bench report results/demo
    python -m saac.bench demo            # the short default protocol, then its report

From Python::

    from saac.bench import from_preset, run, report, RunOptions
    run(from_preset("short", models=["A3C-LSTM", "HPA3C"]), "results/short", RunOptions(num_cpus=2))
    print(report("results/short").table2)
"""

from saac.bench.config import PRESETS, ProtocolConfig, check_env, from_preset, validate
from saac.bench.models import MODELS, ModelSpec
from saac.bench.protocol import ConfigMismatch, RunOptions, load_config, run
from saac.bench.report import Report, report

__all__ = [
    "MODELS",
    "PRESETS",
    "ConfigMismatch",
    "ModelSpec",
    "ProtocolConfig",
    "Report",
    "RunOptions",
    "check_env",
    "from_preset",
    "load_config",
    "report",
    "run",
    "validate",
]
