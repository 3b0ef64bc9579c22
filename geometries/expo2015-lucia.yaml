# EXPO 2015 "Lucia" (ISW, University of Stuttgart: the cable robot shown at the Milan EXPO 2015, left
# unit), 8 cables. All eight anchors lie above the platform (four near z = 7.06 m, four near z = 6.06 m), so
# the model is suspended; a 1.4 x 0.9 x 0.9 m platform whose frame origin is at its bottom (its upper points
# are 1.15 m above it).
#
# Numbers: copied verbatim from cdprkit shared/robots/expo2015_lucia_tempel.yaml (original source:
#   philipptempel/matlab-tooling @ 3cc48e4fa61154d5be19b111316cd400d2e6b43b, Data/robots/EXPO2015_Lucia.mat,
#   Winch_Positions and Platform_Anchors; the same geometry as WireX config/robots/EXPO2015_Lucia.wcrfx).
#   Numbering: cable_1..cable_8 = the source's cables 1..8. Pulleys (radius 0.1 m) are not modelled: the
#   anchors are the source's winch positions.
# Convention (cdprkit): R = Rx(a)*Ry(b)*Rz(c) (XYZ angles); l_i = || a_i - r - R b_i ||, metres.
#
# Workspace (the source gives none): the anchors' x-y hull is a quadrilateral with corners near
#   (2.1, -6.9), (-3.2, -6.2), (-3.1, 6.2), (2.2, 6.9), centred near x = -0.5; the platform points lie within
#   0.68 m (x) and 0.44 m (y) of its origin and up to 1.15 m above it. Box: x [-1.5, 0.5], y [-3.0, 3.0],
#   z [1.0, 4.0] (ground assumed at z = 0), ±10 deg about each axis. Check (20,000 sampled poses and the box
#   corners, by hand with cdprkit's inverse kinematics): every platform point stays inside the prism over the
#   anchors' hull at least 0.84 m from its sides, at least 0.81 m below the lower anchor plane and 1.06 m above
#   the ground.
name: expo2015-lucia
description: "EXPO 2015 'Lucia' (ISW Stuttgart), 8 cables, suspended (anchors at 6.0-7.1 m)"
source: "philipptempel/matlab-tooling @ 3cc48e4fa61154d5be19b111316cd400d2e6b43b, Data/robots/EXPO2015_Lucia.mat (via cdprkit shared/robots/expo2015_lucia_tempel.yaml)"
frame: world
cables:
  - name: cable_1
    anchor: [2.02668795, -6.930676732, 7.081188139]
    platform: [0.4330294326, -0.2183086584, 1.149945027]
  - name: cable_2
    anchor: [-3.229332807, -6.170117966, 7.049287275]
    platform: [-0.441022643, -0.2228536932, 1.147000186]
  - name: cable_3
    anchor: [-3.113135456, 6.154541471, 7.044751836]
    platform: [-0.4404394548, 0.2211282503, 1.144934068]
  - name: cable_4
    anchor: [2.15071232, 6.851648192, 7.065373326]
    platform: [0.4325100953, 0.2268106268, 1.148399089]
  - name: cable_5
    anchor: [2.099647427, -6.919821433, 6.080702855]
    platform: [0.6818453732, -0.4367812844, 0.275]
  - name: cable_6
    anchor: [-3.272490875, -6.128587125, 6.044045218]
    platform: [-0.6771646534, -0.4368067265, 0.2695336892]
  - name: cable_7
    anchor: [-3.157662052, 6.106954459, 6.045983749]
    platform: [-0.6766257554, 0.434815024, 0.2660069782]
  - name: cable_8
    anchor: [2.218636938, 6.846679936, 6.070717749]
    platform: [0.682027901, 0.4398354561, 0.2724268059]
workspace:
  position_min: [-1.5, -3.0, 1.0]
  position_max: [0.5, 3.0, 4.0]
  rotation_min_deg: [-10.0, -10.0, -10.0]
  rotation_max_deg: [10.0, 10.0, 10.0]
