"""``python -m mmgen.runtime.commands``: the ``mmgen`` command without its console script."""
import sys

from mmgen.runtime.commands.main import entry

sys.exit(entry())
