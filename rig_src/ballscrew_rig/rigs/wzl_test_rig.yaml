# The WZL ball-screw test rig as data (thesis §3.1, §4, §5, §6; ../shared/reference/test_rig.md).
# Every value is {value: ..., source: ...}; the unit is in the key. Frame: z [m] along the spindle
# axis from the motor-side end of the spindle, r [m] from the spindle axis. Component-local frames
# of the nuts have their origin at the component's own axial centre.
# Sources: "thesis <where>", "catalogue <which>", "assumed: <reason>", "calibrated: thesis Table N".
name: WZL ball-screw test rig (thesis coupling test rig)
# The temperature at which every dimension below and the preload hold: thermal strain is relative to it.
assembly_temperature_degC: {value: 20.0, source: "assumed: ISO 1 reference temperature, at which dimensions and preload are stated (also the MTPlus standard temperature, thesis §6.4.1)"}

materials:
  steel:
    density_kg_m3: {value: 7850.0, source: "assumed: typical value for hardened bearing steel / 42CrMo4"}
    specific_heat_J_kgK: {value: 470.0, source: "assumed: typical value for 42CrMo4 at 20 degC"}
    conductivity_W_mK: {value: 42.0, source: "assumed: typical value for 42CrMo4 at 20 degC"}
    youngs_modulus_Pa: {value: 210.0e9, source: "thesis §6.4.1, Table 8"}
    poisson_ratio: {value: 0.3, source: "assumed: usual value for steel"}
    thermal_expansion_1_K: {value: 11.6e-6, source: "thesis §6.4.1"}

lubricant:
  designation: Shell Tonna S3 M68
  density_kg_m3: {value: 876.0, source: "thesis Table 8 (8.76e-7 kg/mm^3)"}
  kinematic_viscosity_20degC_mm2_s: {value: 216.86, source: "thesis Table 8"}
  kinematic_viscosity_40degC_mm2_s: {value: 68.0, source: "catalogue: ISO VG 68 grade of Tonna S3 M68"}
  pressure_viscosity_coefficient_1_Pa: {value: 2.1e-8, source: "assumed: typical mineral oil (Hamrock, Fundamentals of Fluid Film Lubrication)"}
  thermal_conductivity_W_mK: {value: 0.13, source: "assumed: typical mineral oil"}
  temperature_viscosity_coefficient_1_K: {value: 0.058, source: "assumed: Reynolds-law exponent ln(216.86 / 68) / 20 K fitted to the Table 8 and ISO VG 68 viscosities"}

spindle:
  length_m: {value: 1.520, source: "assumed: spindle length not in the text; long enough for a 500 mm pendulum travel plus the nut system and both bearing seats"}
  sections:
    - name: fixed_bearing_journal
      z_start_m: {value: 0.000, source: "assumed: the spindle frame starts at the motor-side end"}
      z_end_m: {value: 0.120, source: "assumed: journal carries the two ZKLF3080 bearings and the motor coupling"}
      outer_diameter_m: {value: 0.030, source: "catalogue: ZKLF3080 bore d = 30 mm"}
    - name: thread
      z_start_m: {value: 0.120, source: "assumed: thread starts after the 120 mm fixed-bearing journal"}
      z_end_m: {value: 1.440, source: "assumed: 1.32 m of thread hold the 0.78 m travel region with run-outs at both ends"}
      outer_diameter_m: {value: 0.040, source: "thesis Table 9: nominal diameter d_m = 40 mm"}
    - name: loose_bearing_journal
      z_start_m: {value: 1.440, source: "assumed: journal follows the thread"}
      z_end_m: {value: 1.520, source: "assumed: 80 mm journal for the two 6206 bearings and a lock nut"}
      outer_diameter_m: {value: 0.030, source: "catalogue: 6206 bore d = 30 mm"}
  thread:
    nominal_diameter_m: {value: 0.040, source: "thesis Table 9"}
    root_diameter_m: {value: 0.0345, source: "assumed: 40 x 10 screw with 6 mm balls, root = d_m - 2 x 2.75 mm"}
    lead_m: {value: 0.010, source: "assumed: 10 mm is the usual lead for a 40 mm screw (test_rig.md)"}
    ball_diameter_m: {value: 0.006, source: "thesis Tables 8, 9 (ball radius 3 mm)"}
    groove_conformity: {value: 0.53, source: "assumed: groove radius / ball diameter, usual 0.52-0.56"}
    contact_angle_deg: {value: 45.0, source: "assumed: usual value (test_rig.md)"}
    groove_depth_length_m: {value: 0.003022, source: "thesis Table 9: Olaru d_W"}
  travel_region:
    z_start_m: {value: 0.480, source: "assumed: spindle surface swept by the nuts"}
    z_end_m: {value: 1.260, source: "assumed: 0.780 m = 156 segments x 5 mm"}
    segments: {value: 156, source: "thesis §4.2.2: 156 equal-area PINs"}

nuts:
  test_nut:
    center_offset_m: {value: 0.0, source: "definition: the nut position is the test nut's centre"}
    length_m: {value: 0.050, source: "assumed: 4 turns of 10 mm lead plus 5 mm at each end"}
    inner_diameter_m: {value: 0.040, source: "assumed: contact surface at the nominal diameter"}
    outer_diameter_m: {value: 0.063, source: "assumed: DIN 69051 body diameter for 40 x 10"}
    flange_outer_diameter_m: {value: 0.093, source: "assumed: DIN 69051 flange for 40 x 10"}
    flange_length_m: {value: 0.015, source: "assumed: DIN 69051 flange width"}
    flange_side: far
    turns: {value: 4, source: "assumed: 84 balls per nut = 4 turns x 21 balls"}
    balls_per_turn: {value: 21, source: "assumed: 21 x 6 mm balls fill one 126.1 mm helix turn"}
    groove_conformity: {value: 0.53, source: "assumed: groove radius / ball diameter"}
    contact_angle_deg: {value: 45.0, source: "assumed: usual value"}
  counter_nut:
    center_offset_m: {value: 0.059, source: "assumed: ball tracks 19 mm apart across the spacer as near 1231/1250 mm in thesis §6.5"}
    length_m: {value: 0.050, source: "assumed: identical to the test nut"}
    inner_diameter_m: {value: 0.040, source: "assumed: same bore as the test nut (same screw)"}
    outer_diameter_m: {value: 0.063, source: "assumed: same body as the test nut (double-nut pair)"}
    flange_outer_diameter_m: {value: 0.063, source: "assumed: counter nut without flange"}
    flange_length_m: {value: 0.0, source: "assumed: counter nut without flange"}
    flange_side: far
    turns: {value: 4, source: "assumed: symmetric double nut, as the test nut"}
    balls_per_turn: {value: 21, source: "assumed: symmetric double nut, as the test nut"}
    groove_conformity: {value: 0.53, source: "assumed: same grinding as the test nut"}
    contact_angle_deg: {value: 45.0, source: "assumed: same as the test nut"}
  support_nut:
    center_offset_m: {value: -0.145, source: "assumed: support nut on its own table, 145 mm towards the motor"}
    length_m: {value: 0.050, source: "assumed: same nut type as the test nut (a single nut)"}
    inner_diameter_m: {value: 0.040, source: "assumed: same bore as the test nut (same screw)"}
    outer_diameter_m: {value: 0.063, source: "assumed: same nut type as the test nut"}
    flange_outer_diameter_m: {value: 0.093, source: "assumed: same nut type as the test nut (DIN 69051)"}
    flange_length_m: {value: 0.015, source: "assumed: same nut type as the test nut (DIN 69051)"}
    flange_side: near
    turns: {value: 4, source: "assumed: same nut type as the test nut"}
    balls_per_turn: {value: 21, source: "assumed: same nut type as the test nut"}
    groove_conformity: {value: 0.53, source: "assumed: same nut type as the test nut"}
    contact_angle_deg: {value: 45.0, source: "assumed: same nut type as the test nut"}

preload:
  force_N: {value: 2500.0, source: "assumed: about 6 % of the dynamic load rating of a 40 x 10 double nut"}
  spacer_stiffness_N_m: {value: 1.0e10, source: "assumed: 'very stiff spring' of thesis §2.3.1, about 100 x the ball-set stiffness"}
  spacer_length_m: {value: 0.009, source: "assumed: gap between test nut and counter nut bodies"}

displacement_sensor:
  # The LVDT of the WZL rig (thesis §3.1-3.2, Fig. 19): held by the support nut, it "measures the
  # relative displacement between the Test Nut and the Spindle" and is zeroed before each test; the
  # thesis compares its reading with MTPlus' test nut relative to the spindle next to it (§6.5,
  # Fig. 48). Fig. 19 is not in the text, so where the holder sits on the load path is unknown; the
  # default reads what the thesis compares: the test nut relative to the screw thread next to it
  # (no spindle wind-up: a point riding the thread turns with the spindle there). `mount:
  # support_nut` models a holder clamped on a support nut that rides the thread at
  # nuts.support_nut.center_offset_m: then the spindle's strain and twist between the two nuts and
  # the holder's growth (holder at mean(T3, T4)) are in the reading.
  mount: thread_at_test_nut
  holder_length_m: {value: 0.120, source: "assumed: (mount support_nut only) from the support nut's centre (nuts.support_nut.center_offset_m = -0.145 m) to the test nut's motor-side face (0.025 m from its centre)"}
  holder_material: steel
  touch_point_z_m: {value: -0.025, source: "assumed: (mount support_nut only) the LVDT tip touches the test nut's motor-side face (test nut frame), the face that looks at the support nut"}

load_test:
  # The load sensor sits between the hydraulic actuator and the test nut (thesis §3.2); part of the
  # measured force can end in the test-nut table's guides instead of the balls, or the load sensor
  # can read an offset. Calibrated on the rig's cold load test (scenarios/calibration_wzl_cold.yaml);
  # the overlay scenarios/calibrated/wzl_cold/rig_overlay.yaml carries the value.
  force_offset_N: {value: 0.0, source: "assumed: no force lost before the test nut (uncalibrated rig)"}

sockets:
  test_nut_socket:
    holds: [test_nut, counter_nut]
    center_offset_m: {value: 0.0295, source: "assumed: centred over test nut + spacer + counter nut"}
    length_m: {value: 0.109, source: "assumed: covers both nuts and the spacer"}
    inner_diameter_m: {value: 0.065, source: "assumed: 1 mm radial gap to the nut bodies (thesis §4.1 gap)"}
    outer_diameter_m: {value: 0.130, source: "assumed: 32 mm wall, a stiff housing for the 93 mm flange and its screws"}
  support_nut_socket:
    holds: [support_nut]
    center_offset_m: {value: -0.145, source: "assumed: centred on the support nut"}
    length_m: {value: 0.050, source: "assumed: as long as the support nut"}
    inner_diameter_m: {value: 0.065, source: "assumed: same 1 mm radial gap as the test-nut socket"}
    outer_diameter_m: {value: 0.130, source: "assumed: same housing as the test-nut socket"}

tables:
  test_nut_table:
    carries: test_nut_socket
    width_m: {value: 0.300, source: "assumed: plate across the guide rails"}
    length_m: {value: 0.250, source: "assumed: along z, room for the 109 mm socket and its screws"}
    thickness_m: {value: 0.030, source: "assumed: 30 mm steel plate, usual for a test-rig carriage plate"}
    guide_contact_area_m2: {value: 0.0096, source: "assumed: 4 guide carriages of 60 x 40 mm"}
  support_nut_table:
    carries: support_nut_socket
    width_m: {value: 0.300, source: "assumed: spans the same guide rails as the test-nut table"}
    length_m: {value: 0.150, source: "assumed: shorter plate: it only carries the LVDT holder"}
    thickness_m: {value: 0.030, source: "assumed: as the test-nut table"}
    guide_contact_area_m2: {value: 0.0096, source: "assumed: same 4 guide carriages as the test-nut table"}

supports:
  fixed_bearing_support:
    bearing: fixed
    width_m: {value: 0.180, source: "assumed: pillow block across z"}
    height_m: {value: 0.150, source: "assumed: bore axis 75 mm above the bed, 35 mm wall above the 80 mm bore"}
    length_m: {value: 0.080, source: "assumed: along z, holds the two 28 mm ZKLF3080 bearings and covers"}
    bore_diameter_m: {value: 0.080, source: "catalogue: ZKLF3080 outer diameter D = 80 mm"}
    base_contact_area_m2: {value: 0.0144, source: "assumed: full base 180 x 80 mm"}
  loose_bearing_support:
    bearing: loose
    width_m: {value: 0.150, source: "assumed: pillow block for a 62 mm bore"}
    height_m: {value: 0.130, source: "assumed: same axis height as the fixed-bearing support less its base plate"}
    length_m: {value: 0.060, source: "assumed: holds two 16 mm bearings with covers"}
    bore_diameter_m: {value: 0.062, source: "catalogue: 6206 outer diameter D = 62 mm"}
    base_contact_area_m2: {value: 0.009, source: "assumed: full base 150 x 60 mm"}

bearing_dummies:
  fixed_bearing_dummy:
    bearing: fixed
    z_start_m: {value: 0.040, source: "assumed: 40 mm from the spindle end leave room for the motor coupling"}
    z_end_m: {value: 0.096, source: "catalogue: 2 x ZKLF3080 width 28 mm"}
    inner_diameter_m: {value: 0.030, source: "catalogue: ZKLF3080 d"}
    outer_diameter_m: {value: 0.080, source: "catalogue: ZKLF3080 D"}
  loose_bearing_dummy:
    bearing: loose
    z_start_m: {value: 1.460, source: "assumed: 20 mm after the end of the thread"}
    z_end_m: {value: 1.492, source: "catalogue: 2 x 6206 width 16 mm"}
    inner_diameter_m: {value: 0.030, source: "catalogue: 6206 d"}
    outer_diameter_m: {value: 0.062, source: "catalogue: 6206 D"}

bearings:
  fixed:
    designation: 2 x ZKLF3080-2RS-PE
    count: {value: 2, source: "thesis §3.1"}
    reference_torque_Nm: {value: 0.5, source: "thesis §4.2.1, §4.4: the thermal model used one ZKLF3080-2RS-PE value (0.5 N m) for the pair; fixBearingFactor 1.514 brings it to the 0.75 N m of ZKLF3080-2RS-2AP-XL"}
  loose:
    designation: 2 x 6206-2RSR
    count: {value: 2, source: "thesis §3.1 (printed as 66206 / 62206; test_rig.md)"}
    f0: {value: 2.0, source: "assumed: catalogue range 1.5-2 for deep-groove ball bearings, upper end for sealed 2RSR"}
    mean_diameter_mm: {value: 46.0, source: "catalogue: 6206 d_M = (30 + 62) / 2"}
    grease_base_oil_viscosity_mm2_s: {value: 70.0, source: "assumed: base-oil viscosity of a standard bearing grease at operating temperature"}

sensors:
  # Each sensor sits on a component; (z_m, r_m) in that component's frame for bodies of revolution,
  # (x_m, y_m, z_m) on the plate/block for tables and supports (x across, y up, z along the axis,
  # origin at the centre of the top face of a table / at the bore axis of a support).
  T1: {component: test_nut, z_m: {value: -0.010, source: "assumed: outer test nut (thesis Fig. 21)"}, r_m: {value: 0.0315, source: "assumed: outer surface"}}
  T2: {component: test_nut, z_m: {value: 0.010, source: "assumed: outer test nut"}, r_m: {value: 0.0315, source: "assumed: outer surface"}}
  T3: {component: support_nut, z_m: {value: -0.010, source: "assumed: outer support nut"}, r_m: {value: 0.0315, source: "assumed: on the outer surface of the component"}}
  T4: {component: support_nut, z_m: {value: 0.010, source: "assumed: outer support nut"}, r_m: {value: 0.0315, source: "assumed: on the outer surface of the component"}}
  T5: {component: test_nut_table, x_m: {value: 0.080, source: "assumed: near the socket"}, y_m: {value: 0.0, source: "assumed: top face"}, z_m: {value: 0.0, source: "assumed: axial position on the component (thesis Fig. 21 shows it only as a picture)"}}
  T6: {component: test_nut_table, x_m: {value: 0.110, source: "assumed: middle of the table half"}, y_m: {value: 0.0, source: "assumed: on the top face of the plate (y = 0) / the side of the block"}, z_m: {value: 0.060, source: "assumed: axial position on the component (thesis Fig. 21 shows it only as a picture)"}}
  T7: {component: test_nut_table, x_m: {value: 0.140, source: "assumed: near the table edge"}, y_m: {value: 0.0, source: "assumed: on the top face of the plate (y = 0) / the side of the block"}, z_m: {value: -0.100, source: "assumed: axial position on the component (thesis Fig. 21 shows it only as a picture)"}}
  T8: {component: support_nut_table, x_m: {value: 0.110, source: "assumed: position on the component (thesis Fig. 21 shows it only as a picture)"}, y_m: {value: 0.0, source: "assumed: on the top face of the plate (y = 0) / the side of the block"}, z_m: {value: 0.0, source: "assumed: axial position on the component (thesis Fig. 21 shows it only as a picture)"}}
  T9: {component: test_nut_socket, z_m: {value: -0.030, source: "assumed: socket outer surface over the test nut"}, r_m: {value: 0.065, source: "assumed: on the outer surface of the component"}}
  T10: {component: test_nut_socket, z_m: {value: 0.030, source: "assumed: socket outer surface over the counter nut"}, r_m: {value: 0.065, source: "assumed: on the outer surface of the component"}}
  T11: {component: ambient, source_note: "metal piece on the motor side (thesis §3.2)"}
  T12: {component: ambient, source_note: "metal piece on the far side (thesis §3.2)"}
  T13: {component: loose_bearing_support, x_m: {value: 0.060, source: "assumed: side face"}, y_m: {value: 0.0, source: "assumed: on the top face of the plate (y = 0) / the side of the block"}, z_m: {value: 0.0, source: "assumed: axial position on the component (thesis Fig. 21 shows it only as a picture)"}}
  T14: {component: loose_bearing_support, x_m: {value: 0.0, source: "assumed: top face"}, y_m: {value: 0.050, source: "assumed: on the top face of the plate (y = 0) / the side of the block"}, z_m: {value: 0.0, source: "assumed: axial position on the component (thesis Fig. 21 shows it only as a picture)"}}
  T15: {component: fixed_bearing_support, x_m: {value: 0.070, source: "assumed: side face"}, y_m: {value: 0.0, source: "assumed: on the top face of the plate (y = 0) / the side of the block"}, z_m: {value: 0.0, source: "assumed: axial position on the component (thesis Fig. 21 shows it only as a picture)"}}
  T16: {component: fixed_bearing_support, x_m: {value: 0.0, source: "assumed: top face"}, y_m: {value: 0.060, source: "assumed: on the top face of the plate (y = 0) / the side of the block"}, z_m: {value: 0.0, source: "assumed: axial position on the component (thesis Fig. 21 shows it only as a picture)"}}
  T17: {component: spindle, z_m: {value: 0.870, source: "assumed: thermal-camera point SP1 in the middle of the travel"}, r_m: {value: 0.020, source: "thesis §3.2: spindle surface"}}
  T18: {component: spindle, z_m: {value: 0.600, source: "assumed: thermal-camera point SP2"}, r_m: {value: 0.020, source: "thesis §3.2: spindle surface"}}

contacts:
  # One conductance per pair (thesis Table 4); `parameter` names the ThermalParameters field.
  - {name: test_nut_screw, parameter: alpha_nut_screw, between: [test_nut.inner, spindle.travel_region]}
  - {name: counter_nut_screw, parameter: alpha_nut_screw, between: [counter_nut.inner, spindle.travel_region]}
  - {name: support_nut_screw, parameter: alpha_nut_screw, between: [support_nut.inner, spindle.travel_region]}
  - {name: nut_counternut, parameter: alpha_nut_counternut, between: [test_nut.face_far, counter_nut.face_near]}
  - {name: test_nut_socket, parameter: alpha_nut_socket, between: [test_nut.flange, test_nut_socket.inner]}
  - {name: counter_nut_socket, parameter: alpha_nut_socket, between: [counter_nut.outer, test_nut_socket.inner]}
  - {name: support_nut_socket, parameter: alpha_nut_socket, between: [support_nut.flange, support_nut_socket.inner]}
  - {name: test_socket_table, parameter: alpha_socket_support, between: [test_nut_socket.base, test_nut_table.top]}
  - {name: support_socket_table, parameter: alpha_socket_support, between: [support_nut_socket.base, support_nut_table.top]}
  - {name: fixed_dummy_spindle, parameter: alpha_bearings_spindle, between: [fixed_bearing_dummy.inner, spindle.fixed_bearing_journal]}
  - {name: loose_dummy_spindle, parameter: alpha_bearings_spindle, between: [loose_bearing_dummy.inner, spindle.loose_bearing_journal]}
  - {name: fixed_dummy_support, parameter: alpha_bearings_supports, between: [fixed_bearing_dummy.outer, fixed_bearing_support.bore]}
  - {name: loose_dummy_support, parameter: alpha_bearings_supports, between: [loose_bearing_dummy.outer, loose_bearing_support.bore]}
  - {name: fixed_support_ground, parameter: alpha_sink, between: [fixed_bearing_support.base, ground]}
  - {name: loose_support_ground, parameter: alpha_sink, between: [loose_bearing_support.base, ground]}
  - {name: test_table_guides, parameter: alpha_sink, between: [test_nut_table.guides, ground]}
  - {name: support_table_guides, parameter: alpha_sink, between: [support_nut_table.guides, ground]}

convection:
  # Thesis Table 1: the correlation of each free surface when its component moves and when it stands still.
  # BG1 spindle, BG2 nuts, BG3 sockets, tables, supports, bearing dummies.
  - {component: spindle, surface: outer, moving: rotating_cylinder, still: horizontal_cylinder}
  - {component: spindle, surface: faces, moving: vertical_plane, still: vertical_plane}
  - {component: test_nut, surface: outer, moving: moving_cylinder, still: horizontal_cylinder}
  - {component: test_nut, surface: faces, moving: moving_plane_lengthwise, still: vertical_plane}
  - {component: test_nut, surface: gap, moving: horizontal_gap, still: horizontal_gap}
  - {component: counter_nut, surface: gap, moving: horizontal_gap, still: horizontal_gap}
  - {component: counter_nut, surface: faces, moving: moving_plane_lengthwise, still: vertical_plane}
  - {component: support_nut, surface: outer, moving: moving_cylinder, still: horizontal_cylinder}
  - {component: support_nut, surface: faces, moving: moving_plane_lengthwise, still: vertical_plane}
  - {component: test_nut_socket, surface: outer, moving: moving_cylinder, still: horizontal_cylinder}
  - {component: test_nut_socket, surface: faces, moving: moving_plane_lengthwise, still: vertical_plane}
  - {component: support_nut_socket, surface: outer, moving: moving_cylinder, still: horizontal_cylinder}
  - {component: support_nut_socket, surface: faces, moving: moving_plane_lengthwise, still: vertical_plane}
  - {component: test_nut_table, surface: top, moving: moving_plane_lengthwise, still: horizontal_plane_up}
  - {component: test_nut_table, surface: bottom, moving: moving_plane_lengthwise, still: horizontal_plane_down}
  - {component: test_nut_table, surface: sides, moving: moving_plane_lengthwise, still: vertical_plane}
  - {component: support_nut_table, surface: top, moving: moving_plane_lengthwise, still: horizontal_plane_up}
  - {component: support_nut_table, surface: bottom, moving: moving_plane_lengthwise, still: horizontal_plane_down}
  - {component: support_nut_table, surface: sides, moving: moving_plane_lengthwise, still: vertical_plane}
  - {component: fixed_bearing_support, surface: top, moving: horizontal_plane_up, still: horizontal_plane_up}
  - {component: fixed_bearing_support, surface: sides, moving: vertical_plane, still: vertical_plane}
  - {component: fixed_bearing_support, surface: faces, moving: vertical_plane, still: vertical_plane}
  - {component: loose_bearing_support, surface: top, moving: horizontal_plane_up, still: horizontal_plane_up}
  - {component: loose_bearing_support, surface: sides, moving: vertical_plane, still: vertical_plane}
  - {component: loose_bearing_support, surface: faces, moving: vertical_plane, still: vertical_plane}
  - {component: fixed_bearing_dummy, surface: faces, moving: vertical_plane, still: vertical_plane}
  - {component: loose_bearing_dummy, surface: faces, moving: vertical_plane, still: vertical_plane}

stribeck_table:
  # "Measured Stribeck curve" of the nut system, no external load (thesis §5, §6.5). The numbers are
  # not in the text, only the shape (rises with speed): replace with a measured curve.
  speed_rpm: {value: [0.0, 50.0, 100.0, 250.0, 500.0, 750.0, 1000.0, 1500.0, 2000.0], source: "assumed: shape of thesis Figs. 34-39"}
  torque_Nm: {value: [0.30, 0.32, 0.34, 0.38, 0.45, 0.51, 0.56, 0.64, 0.70], source: "assumed: drag torque of a preloaded 40 x 10 double nut, rising with speed"}

friction:
  steinert:
    B: {value: 0.9, source: "thesis Table 8"}
    C: {value: 1.0, source: "thesis Table 8"}
    roughness_ball_um: {value: 0.107, source: "thesis Table 8 (roughness roller)"}
    roughness_groove_um: {value: 0.15, source: "thesis Table 8 (roughness ring)"}
    slide_friction: {value: 0.1, source: "thesis Table 8"}
    slide_friction_adjusted: {value: 0.13, source: "thesis §5.1 adjustment"}
    coulomb_friction: {value: 0.1, source: "thesis Table 8"}
    coulomb_friction_adjusted: {value: 0.13, source: "thesis §5.1 adjustment"}
    damping_constant: {value: 0.007, source: "thesis Table 8 (0.7 %)"}
  olaru:
    B: {value: 1.42, source: "thesis Table 9"}
    C: {value: 0.8, source: "thesis Table 9"}
    roughness_ball_um: {value: 0.08, source: "thesis Table 9"}
    roughness_groove_um: {value: 0.3, source: "thesis Table 9"}
    mu_0: {value: 0.2, source: "thesis Table 9"}
    mu_0_adjusted: {value: 0.1, source: "thesis §5.2 adjustment"}
    mu_min: {value: 0.01, source: "assumed: lower bound of Eq. 10 (thesis: 'a calculation parameter')"}
    ball_friction: {value: 0.1, source: "thesis Table 9 (friction coefficient of the balls)"}
    slide_friction: {value: 0.1, source: "thesis Table 9"}

thermal_parameters:
  literature:
    fix_bearing_factor: {value: 1.0, source: "thesis Table 6"}
    loose_bearing_factor: {value: 1.0, source: "thesis Table 6"}
    nut_screw_factor: {value: 1.0, source: "thesis Table 7"}
    internal_conduction: {value: 1.0, source: "thesis Tables 6, 7"}
    alpha_bearings_spindle_W_m2K: {value: 2000.0, source: "thesis §4.4: 2000 W/m^2K where no literature value exists"}
    alpha_bearings_supports_W_m2K: {value: 2000.0, source: "thesis §4.4: 2000 W/m^2K where no literature value exists"}
    alpha_sink_W_m2K: {value: 2000.0, source: "thesis §4.4: 2000 W/m^2K where no literature value exists"}
    alpha_nut_screw_W_m2K: {value: 300.0, source: "thesis Table 7 (Oyanguren et al. 2018)"}
    alpha_nut_counternut_W_m2K: {value: 2000.0, source: "thesis Table 7"}
    alpha_nut_socket_W_m2K: {value: 2000.0, source: "thesis §4.4: 2000 W/m^2K where no literature value exists"}
    alpha_socket_support_W_m2K: {value: 2000.0, source: "thesis Table 7"}
  calibrated:
    fix_bearing_factor: {value: 1.514, source: "calibrated: thesis Table 6"}
    loose_bearing_factor: {value: 0.94, source: "calibrated: thesis Table 6"}
    nut_screw_factor: {value: 1.2298, source: "calibrated: thesis Table 7"}
    internal_conduction: {value: 1.8605, source: "calibrated: thesis §4.4, mean of 1.8265 (Table 6) and 1.8945 (Table 7)"}
    alpha_bearings_spindle_W_m2K: {value: 2286.0, source: "calibrated: thesis Table 6"}
    alpha_bearings_supports_W_m2K: {value: 2286.0, source: "calibrated: thesis Table 6"}
    alpha_sink_W_m2K: {value: 323.82, source: "calibrated: thesis Table 6"}
    alpha_nut_screw_W_m2K: {value: 40.0, source: "calibrated: thesis Table 7"}
    alpha_nut_counternut_W_m2K: {value: 2808.9, source: "calibrated: thesis Table 7"}
    alpha_nut_socket_W_m2K: {value: 400.0, source: "calibrated: thesis Table 7"}
    alpha_socket_support_W_m2K: {value: 400.0, source: "calibrated: thesis Table 7"}

thermal_mesh:
  # Axisymmetric (r, z) finite-element mesh of the thermal model (bilinear quadrilaterals). Each
  # component is tiled by a tensor grid whose intervals are cut at every geometric edge and contact
  # end, then subdivided into ceil(length / element size) equal elements, times `refinement`. In the
  # travel region the spindle has `refinement` elements per surface segment (156 segments).
  # Default sizes: the coarsest that passes the mesh convergence criterion (refining uniformly
  # once changes no virtual sensor by more than 0.05 K after 3 h at 500 rpm).
  refinement: {value: 1, source: "assumed: converged default (benchmarks/thermal_convergence.py)"}
  spindle_radial_element_m: {value: 0.015, source: "assumed: mesh setting, Biot number of the spindle < 0.01"}
  spindle_axial_element_m: {value: 0.020, source: "assumed: mesh setting outside the travel region"}
  nut_radial_element_m: {value: 0.006, source: "assumed: mesh setting; 3 node lines across the 11.5 mm nut wall, so with the axial size below the counter nut has 63 and the test nut 84 coupling nodes, at least twice minimum_nodes = 30 (thesis §6.3)"}
  nut_axial_element_m: {value: 0.0025, source: "assumed: mesh setting; half the mechanical nut element (50 mm / 10 = 5 mm), so every nut element holds three node columns"}
  socket_radial_element_m: {value: 0.0325, source: "assumed: mesh setting"}
  socket_axial_element_m: {value: 0.03, source: "assumed: mesh setting"}
  bearing_dummy_radial_element_m: {value: 0.025, source: "assumed: mesh setting"}
  bearing_dummy_axial_element_m: {value: 0.028, source: "assumed: mesh setting"}
  support_radial_element_m: {value: 0.04, source: "assumed: mesh setting of the equivalent annulus"}
  support_axial_element_m: {value: 0.08, source: "assumed: mesh setting of the equivalent annulus"}
  table_radial_element_m: {value: 0.05, source: "assumed: mesh setting of the equivalent disk"}
  table_thickness_element_m: {value: 0.03, source: "assumed: mesh setting of the equivalent disk"}
  socket_base_contact_width_m: {value: 0.10, source: "assumed: flat base of a nut socket on its table (width across the axis); contact area = width x socket length"}
