"""Controllers, registered by name (see :mod:`cmommt.controllers.base`).

Importing this package registers the built-in controllers; ``cmommt controllers`` lists them.
"""

from cmommt.controllers import (
    acmommt,  # noqa: F401  (registers "acmommt", "local")
    baselines,  # noqa: F401  (registers "random")
    learned,  # noqa: F401  (registers "learned")
    mpc,  # noqa: F401  (registers "mpc-seed", "mpc", "mpc-central")
    mpc_coop,  # noqa: F401  (registers "mpc-coop")
)
from cmommt.controllers.base import (
    Command,
    Controller,
    DecentralizedController,
    Observation,
    RobotCommand,
    WorldState,
    available_controllers,
    get_controller,
    make_controller,
    parse_params,
    register_controller,
)

__all__ = [
    "Command", "Controller", "DecentralizedController", "Observation", "RobotCommand",
    "WorldState", "available_controllers", "get_controller", "make_controller",
    "parse_params", "register_controller",
]
