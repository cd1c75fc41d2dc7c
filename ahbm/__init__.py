"""ahbm — a MuJoCo surrogate of the Chalmers Active Human Body Model's muscle controller.

The blocks of the thesis's Fig 4-1 (Andersson 2013), one module each:
:mod:`ahbm.angle`, :mod:`ahbm.delay`, :mod:`ahbm.pid`, :mod:`ahbm.recruitment`,
:mod:`ahbm.activation`, :mod:`ahbm.muscle`; :mod:`ahbm.controller` chains them.
"""
__version__ = "0.1.0"

from . import gl as _gl

_gl.choose()        # before anything imports mujoco: offscreen rendering on headless machines
