"""mehpp-cad: design tool for magneto-elastic hysteresis peristaltic pumps.

SI units are used for all inputs and outputs of the library; design files and
exported CAD use millimetres. Heavy dependencies (cadquery, magpylib, trimesh,
matplotlib) are imported only inside the functions that need them.
"""

__version__ = "0.1.0"
__all__ = ["__version__"]
