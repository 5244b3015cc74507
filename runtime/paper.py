"""The paper's scenario moved to :mod:`mmgen.runtime.builders.paper`, the random builder to
:mod:`mmgen.runtime.builders.random`; this module keeps the old import path working."""
from .builders.paper import *  # noqa: F401,F403
from .builders.random import random_layout, random_scenario  # noqa: F401
