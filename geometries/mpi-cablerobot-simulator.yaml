# The CableRobot Simulator (Max Planck Institute for Biological Cybernetics, Tuebingen), 8 cables, fully
# constrained (4 anchors high, 4 low, at the corners of the hall), a 5 m cabin for a passenger.
#
# Numbers: copied verbatim from cdprkit shared/robots/cablerobot_simulator_mpi_caspr.yaml, cable set 'original'
#   (original source: darwinlau/CASPR @ a6971eeb65c4167ac856d147fc37443b07d0010d,
#   data/model_config/models/SCDM/spatial_manipulators/The_Cable_Robot_Simulator/The_Cable_Robot_Simulator_cables.xml,
#   added to CASPR in commit 6d7e53ef, 2016-10-13). Robot: P. Miermeister, M. Lachele, R. Boss, C. Masone,
#   C. Schenk, J. Tesch, M. Kerger, H. Teufel, A. Pott and H. H. Bulthoff, "The CableRobot Simulator: Large
#   Scale Motion Platform Based on Cable Robot Technology", IEEE/RSJ IROS 2016, pp. 3024-3029.
#   The CASPR numbers have 0.1 m resolution: an approximate model, not measured values.
#   World origin at a corner of the frame; numbering cable_1..cable_8 = CASPR "cable 1".."cable 8".
# Convention (cdprkit): R = Rx(a)*Ry(b)*Rz(c) (XYZ angles); l_i = || a_i - r - R b_i ||, metres (CASPR's
#   SPATIAL_EULER_XYZ is the same).
#
# Workspace (no source gives one; CASPR's q_min/q_max are the hall 0..12 x 0..15 x 0..10 m and ±180 deg): the
#   anchors span x 0.42..11.3, y 0.5..14.9, z 0.6..8.0 (their hull is close to the box x 0.8..11.2, y 0.6..14.6,
#   z 1.2..7.9). The platform points reach 1.5 m in x, 1.3 m in y and 0.7 m in z from the cabin origin (at most
#   1.7 m away). Box: the hull's middle, shrunk by about the platform's reach plus a metre: x [3.5, 8.5],
#   y [4.0, 11.0], z [3.0, 5.5], ±15 deg about each axis. Check (20,000 sampled poses and the box corners): every
#   platform point stays inside the anchors' convex hull, at least 0.70 m from its faces.
name: mpi-cablerobot-simulator
description: "The CableRobot Simulator (MPI for Biological Cybernetics), 8 cables, fully constrained, CASPR model (0.1 m resolution)"
source: "Miermeister et al., The CableRobot Simulator, IEEE/RSJ IROS 2016, pp. 3024-3029; numbers from darwinlau/CASPR @ a6971eeb65c4167ac856d147fc37443b07d0010d, data/model_config/models/SCDM/spatial_manipulators/The_Cable_Robot_Simulator/The_Cable_Robot_Simulator_cables.xml, set original (via cdprkit shared/robots/cablerobot_simulator_mpi_caspr.yaml)"
frame: world
cables:
  - name: cable_1
    anchor: [0.8, 14.9, 7.9]
    platform: [-1.4, 0.5, -0.7]
  - name: cable_2
    anchor: [0.8, 14.9, 0.6]
    platform: [-0.8, 1.2, 0.7]
  - name: cable_3
    anchor: [11.3, 14.6, 7.9]
    platform: [1.5, 0.4, -0.7]
  - name: cable_4
    anchor: [11.3, 14.6, 1.2]
    platform: [1.0, 1.1, 0.7]
  - name: cable_5
    anchor: [11.2, 0.6, 7.9]
    platform: [0.8, -1.3, -0.7]
  - name: cable_6
    anchor: [11.2, 0.5, 1.2]
    platform: [1.4, -0.6, 0.7]
  - name: cable_7
    anchor: [0.42, 0.5, 8.0]
    platform: [-0.9, -1.2, -0.7]
  - name: cable_8
    anchor: [0.42, 0.5, 0.7]
    platform: [-1.4, -0.4, 0.7]
workspace:
  position_min: [3.5, 4.0, 3.0]
  position_max: [8.5, 11.0, 5.5]
  rotation_min_deg: [-15.0, -15.0, -15.0]
  rotation_max_deg: [15.0, 15.0, 15.0]
