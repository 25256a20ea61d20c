"""Section mechanics: the wall law p(z) of one membrane section (chamber pressure vs height).

A ladder of models shares one geometry (`geometry.SectionGeometry`) and one
result type (`geometry.SectionCurve`): the small-deflection plate (linear),
a large-deflection 1-D wall (frame) and the plane-strain finite-element
reference (fe, scikit-fem, imported only where it runs).
"""

from .frame import AxialLaw, frame_deformed_midline, frame_section_curve, frame_section_curves
from .geometry import CrossSection, MagnetInclusion, SectionCurve, SectionGeometry, Support, section_geometry

__all__ = ["AxialLaw", "CrossSection", "MagnetInclusion", "SectionCurve", "SectionGeometry", "Support",
           "frame_deformed_midline", "frame_section_curve", "frame_section_curves",
           "section_geometry"]
