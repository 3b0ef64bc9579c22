# IPAnema 1 (Fraunhofer IPA), nominal design, 8 cables (frame 4 x 3 x 2 m, platform 0.12 x 0.12 m).
#
# Numbers: copied verbatim (no rounding) from cdprkit shared/robots/ipanema1_caspr.yaml, cable set 'original'
#   (original source: darwinlau/CASPR @ a6971eeb65c4167ac856d147fc37443b07d0010d,
#   data/model_config/models/SCDM/spatial_manipulators/IPAnema_1/IPAnema_1_cables.xml); the same values are in
#   shared/robots/ipanema1_wirex.yaml (gldkhoward/WireX @ 8a0db46613b6227b7c1898b9128e3eddea4b08eb,
#   wirex-master/config/robots/IPAnema.wcrfx, written there with 6 decimals).
#   Publication named in the CASPR header: A. Pott, H. Mutherich, W. Kraus, V. Schmidt, P. Miermeister, A. Verl,
#   "IPAnema: A family of Cable-Driven Parallel Robots for Industrial Applications", in Cable-Driven Parallel
#   Robots, Mechanisms and Machine Science vol. 12, Springer, pp. 119-134.
#   The platform is coplanar (all b_z = 0) and its points are repeated: b5..b8 = b1..b4. Kept exactly as in the
#   source (do not "fix" them).
# Convention (cdprkit): R = Rx(a)*Ry(b)*Rz(c) (XYZ angles, degrees in the workspace block);
#   l_i = || a_i - r - R b_i ||, a_i = anchor (world frame), b_i = platform point (platform frame), metres.
#   The CASPR header states SPATIAL_EULER_XYZ, R = Rx(alpha)*Ry(beta)*Rz(gamma), i.e. the same convention.
#   Checked against WireX unit-test IK lengths (shared/robots/fk_ik_reference_cases.yaml, wirex_ipanema1design).
#
# Workspace (no source gives bounds; CASPR q_min/q_max are only joint bounds): a box well inside the convex hull
#   of the anchors (x +-2, y +-1.5, z 0..2): x [-1.2, 1.2], y [-0.8, 0.8], z [0.4, 1.6], +-15 deg about each axis.
#   This leaves >= 0.4 m between r and the hull, and >= 0.37 m for every platform point.
name: ipanema1
description: "IPAnema 1 (Fraunhofer IPA) nominal design, 8 cables, coplanar platform with repeated points"
source: "darwinlau/CASPR @ a6971eeb65c4167ac856d147fc37443b07d0010d, data/model_config/models/SCDM/spatial_manipulators/IPAnema_1/IPAnema_1_cables.xml, cable set original (= gldkhoward/WireX @ 8a0db46613b6227b7c1898b9128e3eddea4b08eb, wirex-master/config/robots/IPAnema.wcrfx); Pott et al., IPAnema: A family of Cable-Driven Parallel Robots for Industrial Applications, Cable-Driven Parallel Robots, MMS vol. 12, Springer, pp. 119-134 (via cdprkit shared/robots/ipanema1_caspr.yaml)"
frame: world
cables:
  - name: cable_1
    anchor: [-2.0, 1.5, 2.0]
    platform: [-0.06, 0.06, 0.0]
  - name: cable_2
    anchor: [2.0, 1.5, 2.0]
    platform: [0.06, 0.06, 0.0]
  - name: cable_3
    anchor: [2.0, -1.5, 2.0]
    platform: [0.06, -0.06, 0.0]
  - name: cable_4
    anchor: [-2.0, -1.5, 2.0]
    platform: [-0.06, -0.06, 0.0]
  - name: cable_5
    anchor: [-2.0, 1.5, 0.0]
    platform: [-0.06, 0.06, 0.0]
  - name: cable_6
    anchor: [2.0, 1.5, 0.0]
    platform: [0.06, 0.06, 0.0]
  - name: cable_7
    anchor: [2.0, -1.5, 0.0]
    platform: [0.06, -0.06, 0.0]
  - name: cable_8
    anchor: [-2.0, -1.5, 0.0]
    platform: [-0.06, -0.06, 0.0]
workspace:
  position_min: [-1.2, -0.8, 0.4]
  position_max: [1.2, 0.8, 1.6]
  rotation_min_deg: [-15.0, -15.0, -15.0]
  rotation_max_deg: [15.0, 15.0, 15.0]
