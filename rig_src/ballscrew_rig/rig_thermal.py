"""The thermal model's rig data: its eleven parameters in the rig's two sets (thesis Tables 4-7)
and the settings of its axisymmetric finite-element mesh.
"""
from __future__ import annotations

from pydantic import Field, create_model

from .validation import PosFloat, StrictModel
from .vocabulary import THERMAL_PARAMETER_NAMES, THERMAL_PARAMETER_SETS

ThermalParameterSet = create_model(
    "ThermalParameterSet", __base__=StrictModel, __module__=__name__,
    __doc__="The calibration parameters of thesis Tables 4 and 5 (one set), one field per "
            "``ballscrew_rig.vocabulary.THERMAL_PARAMETER_NAMES``.",
    **{name: (float, PosFloat) for name in THERMAL_PARAMETER_NAMES})

ThermalParameterSets = create_model(
    "ThermalParameterSets", __base__=StrictModel, __module__=__name__,
    __doc__="The rig's parameter sets, one field per ``ballscrew_rig.vocabulary.THERMAL_PARAMETER_SETS``.",
    **{name: (ThermalParameterSet, ...) for name in THERMAL_PARAMETER_SETS})


class ThermalMesh(StrictModel):
    """Mesh settings of the axisymmetric thermal finite-element model.

    Element sizes are upper bounds [m]: every interval between geometric edges is cut into
    ``ceil(length / size)`` equal elements, times ``refinement`` (a uniform refinement factor).
    In the spindle's travel region there are ``refinement`` elements per surface segment.
    ``socket_base_contact_width_m`` is a property of the equivalent bodies: the flat base of a nut
    socket on its table (contact area = width x socket length).
    """

    refinement: int = Field(ge=1, le=8)
    spindle_radial_element_m: float = PosFloat
    spindle_axial_element_m: float = PosFloat
    nut_radial_element_m: float = PosFloat
    nut_axial_element_m: float = PosFloat
    socket_radial_element_m: float = PosFloat
    socket_axial_element_m: float = PosFloat
    bearing_dummy_radial_element_m: float = PosFloat
    bearing_dummy_axial_element_m: float = PosFloat
    support_radial_element_m: float = PosFloat
    support_axial_element_m: float = PosFloat
    table_radial_element_m: float = PosFloat
    table_thickness_element_m: float = PosFloat
    socket_base_contact_width_m: float = PosFloat
