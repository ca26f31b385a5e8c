"""Controllers, registered by name (see :mod:`cmommt.controllers.base`).

Importing this package registers the built-in controllers; ``cmommt controllers`` lists them.
"""

from cmommt.controllers import baselines  # noqa: F401  (registers "random")
from cmommt.controllers import acmommt  # noqa: F401  (registers "acmommt", "local")
from cmommt.controllers import mpc  # noqa: F401  (registers "mpc-seed", "mpc", "mpc-central")
from cmommt.controllers import mpc_coop  # noqa: F401  (registers "mpc-coop")
from cmommt.controllers import learned  # noqa: F401  (registers "learned")
from cmommt.controllers import lattice  # noqa: F401  (registers "lattice")
from cmommt.controllers.base import (
    Command,
    Controller,
    DecentralizedController,
    Decision,
    Message,
    Observation,
    RobotCommand,
    RobotController,
    WorldState,
    available_controllers,
    get_controller,
    make_controller,
    parse_params,
    register_controller,
)

__all__ = [
    "Command", "Controller", "DecentralizedController", "Decision", "Message", "Observation",
    "RobotCommand", "RobotController", "WorldState", "available_controllers", "get_controller", "make_controller",
    "parse_params", "register_controller",
]
