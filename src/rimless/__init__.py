"""rimless: when does each foot of a rimless-wheel rover touch the ground, from motor currents.

Layers (each depends only on those above it):

- :mod:`rimless.params`, :mod:`rimless.recording`: what a rover and a recording are;
- :mod:`rimless.model`: the drive-chain model, expected free-wheel and contact currents;
- :mod:`rimless.signal`: Savitzky-Golay filtering, offline and streaming;
- :mod:`rimless.detect`, :mod:`rimless.evaluate`: contact detectors and their metrics;
- :mod:`rimless.io`, :mod:`rimless.sim`, :mod:`rimless.report`, :mod:`rimless.cli`: files,
  the MuJoCo simulator, reports and the command line.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
