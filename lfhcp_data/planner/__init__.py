"""The paper's transformer motion planner trained on lfhcp datasets (issue 16, docs/method.md section 10).

``train_planner`` trains, evaluates and writes a model folder; ``load_planner`` reads one back.
"""

from lfhcp_data.planner.folder import LoadedPlanner, load_planner
from lfhcp_data.planner.model import MotionPlannerTransformer
from lfhcp_data.planner.run import TrainingSummary, train_planner

__all__ = ["LoadedPlanner", "MotionPlannerTransformer", "TrainingSummary", "load_planner", "train_planner"]
