"""``python -m cowvla …`` is ``cowvla …``; torchrun starts it this way (``torchrun … -m cowvla train …``)."""

import sys

from cowvla.cli import main

sys.exit(main())
