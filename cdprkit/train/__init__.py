"""The retraining pipeline (paper, section 3.1): sample -> conversion -> train -> refine -> calibrate
-> bundle.

See docs/pipeline.md. `train_bundle` builds one bundle, `retrain` every bundle under a folder.
"""

from .params import Pipeline, default_pipeline, load_pipeline, parse_pipeline
from .run import RetrainResult, RunResult, StageReport, retrain, stage_keys, train_bundle

__all__ = [
    "Pipeline",
    "RetrainResult",
    "RunResult",
    "StageReport",
    "default_pipeline",
    "load_pipeline",
    "parse_pipeline",
    "retrain",
    "stage_keys",
    "train_bundle",
]
