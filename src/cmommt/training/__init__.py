"""Training the ``learned`` controller's policy (``cmommt train``).

Running a trained policy needs numpy only (:mod:`cmommt.controllers.learned`); training
needs the optional extra ``train`` (``pip install 'cmommt[train]'``: the ``cma``
package), imported only when a run starts.
"""

from cmommt.training.config import TrainConfig, load_train_config, train_config_from_dict
from cmommt.training.trainer import TrainOutcome, train

__all__ = ["TrainConfig", "TrainOutcome", "load_train_config", "train",
           "train_config_from_dict"]
