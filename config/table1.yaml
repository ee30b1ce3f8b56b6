# ROS 2 parameters of the mooring_monitor node: Table 1 of the paper (SI units).
#   ros2 run cable_buoy_ros mooring_monitor --ros-args --params-file config/table1.yaml
# The cable-buoy CLI reads the same file (cable_buoy_ros.monitor.params_file.load_params_file).
# Names, units and ranges: README "Parameters" / cable_buoy_ros/physics/parameters.py.
#
# The buoy is a 0.6 m drag body (frontal area pi d^2/4) of 50 kg dry mass whose
# displaced volume, 0.16216205011765986 m^3, is chosen so that the net buoyancy is
# five times the cable's weight in water: R_w = (rho_f V_B - M) g / (m_e g L) = 5.
# (A 0.6 m sphere displaces only 0.113 m^3; buoy.volume: 0.0 would mean that sphere.)
mooring_monitor:
  ros__parameters:
    cable:
      length: 40.0                    # m, unstretched, anchor to buoy
      diameter: 0.0155                # m
      density: 4104.52                # kg/m^3
      axial_stiffness: 3100000.0      # N, EA
      added_mass_coefficient: 1.0     # C_ac
      normal_drag_coefficient: 1.05   # C_D
    buoy:
      mass: 50.0                      # kg, dry
      diameter: 0.6                   # m, drag and shedding diameter
      volume: 0.16216205011765986     # m^3, displaced volume V_B (gives R_w = 5)
      drag_coefficient: 0.4           # C_DB
      added_mass_coefficient: 0.5     # C_aB
    water:
      density: 1025.0                 # kg/m^3
    gravity: 9.81                     # m/s^2
    modes:
      count: 6                        # lowest frequencies published per family
      model: "full"                   # 3-D linearisation with drag stiffness and damping (MoorDyn
                                      # within 0.3 %); "variable_tension"; "taut" = the paper's
    viv:
      strouhal_cable: 0.2
      strouhal_buoy: 0.2
      band: 0.2                       # relative half-width of the lock-in band
      warn_multi_mode: false          # node option: multi-mode shedding raises the lock-in warning
      warn_strumming: true            # node option: multi-mode shedding (strumming) is a WARN
    # Node options (read by the node and the replay, not model inputs)
    current:
      deadband: 0.005                 # m/s
    stale_timeout: 10.0               # s
    diagnostic_updater:
      period: 1.0                     # s between diagnostics (and at once on a change)
    fast_path: true                   # answer from the table over current speed once prepared
    table_store: ""                   # directory keeping the tables between runs; "" = not kept
    blas_threads: 1                   # 0 = one per core; 1 is faster here and reproducible
    mooring_id: ""                    # diagnostic hardware_id; "" = the namespace ("mooring")
    frame_id: ""                      # "" = "<namespace>/anchor" ("anchor" in the root namespace)
