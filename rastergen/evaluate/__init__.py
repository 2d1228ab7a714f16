"""``rastergen evaluate``: predictions scored against a dataset's ground truth
(``run``: the scoring; ``metrics``: the scores; ``report``: the files)."""

from rastergen.evaluate.run import EvaluateError, evaluate, metrics

__all__ = ["EvaluateError", "evaluate", "metrics"]
