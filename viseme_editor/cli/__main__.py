"""`python -m viseme_editor.cli`: the same as `viseme-solve`."""

import sys

from viseme_editor.cli import main

sys.exit(main())
