# IPAnema 2 (Fraunhofer IPA), WireX robot file with measured-looking (non-round) values, 8 cables.
#
# Numbers: copied verbatim (no rounding, 6 decimals as written by WireLib) from cdprkit
#   shared/robots/ipanema2_wirex_measured.yaml (original source: gldkhoward/WireX @
#   8a0db46613b6227b7c1898b9128e3eddea4b08eb, wirex-master/config/robots/IPAnema2.wcrfx; copy of WireX by
#   A. Pott, Fraunhofer IPA). No publication is named in that header. Pulley radius (0.25) not modelled.
#   Platform = nominal IPAnema 2 platform shifted by (-0.098, 0, -0.300) (see source header).
# Convention (cdprkit): R = Rx(a)*Ry(b)*Rz(c) (XYZ angles, degrees in the workspace block);
#   l_i = || a_i - r - R b_i ||, a_i = anchor (world frame), b_i = platform point (platform frame), metres.
#   The source header states l_i = || a_i - (r + R b_i) || (WireX point-anchor model).
#
# Workspace (no source gives bounds): a box inside the convex hull of the anchors (x about -4.42..4.34,
#   y -2.918..2.813, z 0.509..4.719; platform about 1.5 x 0.25 x 0.5 m):
#   x [-2, 2], y [-1.2, 1.2], z [1.2, 3.4], +-15 deg about each axis. Margins (sampled poses): r >= 0.65 m and
#   every platform point >= 0.35 m inside the hull.
name: ipanema2
description: "IPAnema 2 (Fraunhofer IPA), measured WireX geometry, 8 cables"
source: "gldkhoward/WireX @ 8a0db46613b6227b7c1898b9128e3eddea4b08eb, wirex-master/config/robots/IPAnema2.wcrfx (via cdprkit shared/robots/ipanema2_wirex_measured.yaml)"
frame: world
cables:
  - name: cable_1
    anchor: [-4.404953, 2.811320, 4.625939]
    platform: [-0.748000, 0.125000, -0.050000]
  - name: cable_2
    anchor: [4.336849, 2.810792, 4.617080]
    platform: [0.552000, 0.125000, -0.050000]
  - name: cable_3
    anchor: [3.923764, -2.917224, 4.701115]
    platform: [0.552000, -0.125000, -0.050000]
  - name: cable_4
    anchor: [-3.993982, -2.914584, 4.718823]
    platform: [-0.748000, -0.125000, -0.050000]
  - name: cable_5
    anchor: [-4.417599, 2.791326, 0.537441]
    platform: [-0.848000, 0.100000, 0.450000]
  - name: cable_6
    anchor: [4.311852, 2.813099, 0.509426]
    platform: [0.652000, 0.100000, 0.450000]
  - name: cable_7
    anchor: [3.902900, -2.918080, 0.518803]
    platform: [0.652000, -0.100000, 0.450000]
  - name: cable_8
    anchor: [-4.001850, -2.916926, 0.557049]
    platform: [-0.848000, -0.100000, 0.450000]
workspace:
  position_min: [-2.0, -1.2, 1.2]
  position_max: [2.0, 1.2, 3.4]
  rotation_min_deg: [-15.0, -15.0, -15.0]
  rotation_max_deg: [15.0, 15.0, 15.0]
