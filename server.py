"""``python server.py``: serves the web app (``web/``); ``--help`` lists the options.

The server itself is ``harness/server.py``, installed as ``harness.server`` (a top-level module
named ``server`` would collide in site-packages). This file keeps the repository's command and
``import server`` working from a checkout: importing it gives that same module.
"""

import sys

from harness import server as _server

if __name__ == "__main__":
    sys.exit(_server.main())
else:
    sys.modules[__name__] = _server
