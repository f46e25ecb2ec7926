"""robdvt: robot-assisted DVT ultrasound examination, simulation first."""

import os

__version__ = "0.1.0"

# A build tree configured with -DROBDVT_CORE_OUTPUT_DIR=DIR puts robdvt._core there; setting
# ROBDVT_CORE_DIR=DIR makes this package import that one instead of python/robdvt/_core*.so.
if os.environ.get("ROBDVT_CORE_DIR"):
    __path__.insert(0, os.environ["ROBDVT_CORE_DIR"])
