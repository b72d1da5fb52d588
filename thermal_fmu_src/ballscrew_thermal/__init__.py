"""Thermal finite-element model of the ball-screw test rig (thesis chapter 4, issue 3).

Public API (docs/interfaces.md): :class:`ThermalModel`, :class:`ThermalInputs`,
:func:`coupling_node_table`, :func:`postprocess_sensor_log`.

Modules (geometry -> mesh -> matrices -> heat sources -> time stepping):
``geometry`` bodies and meshes from the rig alone; ``assembly`` r-weighted FE matrices (scikit-fem);
``network`` contacts (PINs), gaps, convection surfaces, sources, sensors; ``convection`` the Table 1
correlations (compiled, their one implementation); ``air`` CoolProp air data; ``heat_sources``
bearings and nut-screw; ``solver`` banded Cholesky; ``system`` the immutable assembled system;
``state`` what evolves; ``cycle_heat`` the heat of an increment of the operating cycle (the time
integral of the speed-dependent sources); ``schedule`` per-increment sources; ``stepper`` the implicit time stepping;
``kernel`` its compiled (numba) loop; ``simulate`` a cycle run; ``outputs`` sensors and accounts;
``inputs`` inputs and checks; ``model`` the facade ``ThermalModel``; ``reference`` a slow fully
implicit stepper for verification; ``sensors`` the §3.2 post-processing.

Modelling assumptions (each also stated where it is implemented):

1. Axisymmetric (r, z) conduction, bilinear quads, lumped (row-sum) heat capacity; A is multiplied by
   ``internal_conduction``. Steel properties from the rig file, constant in temperature.
2. Bearing supports and tables are equivalent bodies (real volume, so real mass and heat capacity;
   real free-surface and contact areas): a support is an annulus about the spindle axis with the
   real bore; a table is a disk about a vertical axis through its socket. Table sensors are placed
   at r = hypot(x, z) (clamped to the disk edge), support sensors at r = hypot(x, y).
3. Contacts are PIN pairs: PIN temperature = area-weighted mean of its nodes, Q = alpha A (T_a - T_b)
   (Eq. 44/45), spread back over the nodes by the same weights; alpha from the Table 4 parameter
   named in ``rig.contacts``; A = the smaller of the two mesh areas (co-axial cylinders restricted to
   their common axial span) or, for equivalent bodies, the real area (socket base = width x length,
   support base, table guides). Ground is at the ambient temperature.
4. The rig file's test-nut flange (93 mm) is larger than its socket bore (65 mm); the socket is meshed
   as given and the flange rim is coupled to the socket bore over the flange length (the small
   geometric overlap is accepted). The counter nut has both the contact (alpha_nut_socket over its
   outer surface) and the air gap listed in the rig file; both act, in parallel.
5. Air gaps nut-socket (1 mm): Gobin-Perot conduction branch below Ra = 1708 (Nu = 1), Hollands above.
6. Convection (Table 1 per rig.convection): a surface moves when its body moves (spindle: |omega| > 0,
   rotating-cylinder Becker; nuts, sockets, tables: nut speed > 0, laminar flat plate along the
   motion), h = max(moving case, still case); free convection by Churchill-Chu (horizontal
   cylinder), Churchill (vertical plane), VDI (horizontal plane). Air data at the film
   temperature. The part of the spindle momentarily under the nuts keeps its convection (the nuts
   cover < 10 % of it); bearing seats are contacts, not free. Radiation is neglected (§2.4.2).
7. Heat sources: loose bearings Palmgren M0 with d_M^3 (errata), count x factor x |omega|; fixed
   bearings reference torque x factor x |omega|; all of it into the bearing dummy, half on its inner
   and half on its outer surface (§4.2.1). Nut-screw Q = M_rn |omega| nutScrewFactor; half into the
   nut bores, half into the spindle segments under the nuts (overlap-weighted); the torque is the
   test nut + counter nut system (Table 9, 168 balls) and is split between them by loaded ball count
   (84/84). The support nut is not in the measured torque: no friction heat, it only conducts
   (alpha_nut_screw to the spindle, alpha_nut_socket to its socket) and convects. Along an
   operating cycle (``simulate``) every source of an increment is its time mean over the cycle's
   speed within the increment (exact for the pendulum profile and a piecewise-linear torque curve,
   :mod:`ballscrew_thermal.cycle_heat`); ``step`` holds speed and torque.
8. The moving contact uses the time-mean overlap of each nut with each segment along the nut's path
   in the increment (``nut_path_samples`` sub-intervals of constant speed); ``step`` holds the
   position. The nut-screw conductance and the differences of convection and gap coefficients to
   their reference values act explicitly (lagged); see :mod:`ballscrew_thermal.model`.
9. Virtual sensors interpolate the FE field bilinearly at the rig's sensor coordinates (the node
   group around the point); T11 and T12 are the ambient input.
"""
from .geometry import coupling_node_table
from .inputs import ThermalInputs
from .model import ThermalModel
from .outputs import SENSOR_NAMES
from .state import HEAT_FLOW_NAMES
from .sensors import postprocess_sensor_log

__all__ = ["HEAT_FLOW_NAMES", "SENSOR_NAMES", "ThermalInputs", "ThermalModel", "coupling_node_table",
           "postprocess_sensor_log"]
