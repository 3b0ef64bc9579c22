# SEGESTA (University of Duisburg-Essen), 10-cable CASPR model.
#
# Numbers: copied verbatim (no rounding, "-0.0000" kept as written) from cdprkit
#   shared/robots/segesta_caspr_10cables.yaml, cable set 'original' (original source: darwinlau/CASPR @
#   a6971eeb65c4167ac856d147fc37443b07d0010d,
#   data/model_config/models/SCDM/spatial_manipulators/SEGESTA/SEGESTA_cables.xml).
#   Publication named in the CASPR header: C. Reichert and T. Bruckmann, "Unified Contact Force Control Approach
#   for Cable-Driven Parallel Robots using an Impedance/Admittance control strategy", Proc. 14th IFToMM World
#   Congress, pp. 645-654, 2015.
#   Cable 2 and cable 5 anchors break the symmetry of the others; copied as in the source.
#   Not the same as the 8-cable SEGESTA variants (segesta_8cable_variants.yaml).
# Convention (cdprkit): R = Rx(a)*Ry(b)*Rz(c) (XYZ angles, degrees in the workspace block);
#   l_i = || a_i - r - R b_i ||, a_i = anchor (world frame), b_i = platform point (platform frame), metres.
#   The CASPR header states SPATIAL_EULER_XYZ, R = Rx(alpha)*Ry(beta)*Rz(gamma), i.e. the same convention.
#
# Workspace (no source gives bounds; CASPR q_min/q_max are only joint bounds): the frame is small (anchors
#   x +-0.74, y +-0.679, z 0..1.007, about 1.5 x 1.4 x 1 m; platform about 0.08 m). Box around the frame centre
#   with margin: x [-0.35, 0.35], y [-0.3, 0.3], z [0.3, 0.7], +-15 deg about each axis. Margins (sampled poses):
#   r >= 0.25 m and every platform point >= 0.19 m inside the anchors' convex hull.
name: segesta
description: "SEGESTA (Univ. Duisburg-Essen) CDPR, 10-cable CASPR model"
source: "darwinlau/CASPR @ a6971eeb65c4167ac856d147fc37443b07d0010d, data/model_config/models/SCDM/spatial_manipulators/SEGESTA/SEGESTA_cables.xml, cable set original; Reichert and Bruckmann, Unified Contact Force Control Approach for Cable-Driven Parallel Robots using an Impedance/Admittance control strategy, Proc. 14th IFToMM World Congress, pp. 645-654, 2015 (via cdprkit shared/robots/segesta_caspr_10cables.yaml)"
frame: world
cables:
  - name: cable_1
    anchor: [0.7400, -0.6790, 0.0000]
    platform: [0.0400, 0.0000, 0.0350]
  - name: cable_2
    anchor: [-0.7340, -0.6425, 0.0975]
    platform: [-0.0400, 0.0000, 0.0350]
  - name: cable_3
    anchor: [0.7400, -0.6790, 1.0070]
    platform: [0.0375, -0.0375, -0.0350]
  - name: cable_4
    anchor: [-0.7400, -0.6790, 1.0070]
    platform: [-0.0375, -0.0375, -0.0350]
  - name: cable_5
    anchor: [0.7340, 0.6425, 0.0975]
    platform: [0.0400, -0.0000, 0.0350]
  - name: cable_6
    anchor: [-0.7400, 0.6790, 0.0000]
    platform: [-0.0400, -0.0000, 0.0350]
  - name: cable_7
    anchor: [0.7400, 0.6790, 1.0070]
    platform: [0.0375, 0.0375, -0.0350]
  - name: cable_8
    anchor: [-0.7400, 0.6790, 1.0070]
    platform: [-0.0375, 0.0375, -0.0350]
  - name: cable_9
    anchor: [-0.0090, -0.6320, 0.8110]
    platform: [0.0000, -0.0450, 0.0385]
  - name: cable_10
    anchor: [0.0090, 0.6320, 0.8110]
    platform: [0.0000, 0.0450, 0.0385]
workspace:
  position_min: [-0.35, -0.3, 0.3]
  position_max: [0.35, 0.3, 0.7]
  rotation_min_deg: [-15.0, -15.0, -15.0]
  rotation_max_deg: [15.0, 15.0, 15.0]
