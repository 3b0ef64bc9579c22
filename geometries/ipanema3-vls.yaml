# IPAnema 3 (Fraunhofer IPA), configuration "VLS" (IPAnema3-2_VLS, "IPAnema 3.2"), 8 cables, not crossed.
#
# Numbers: copied verbatim (no rounding) from cdprkit shared/robots/ipanema3_VLS_tempel.yaml, whose header gives
#   the original source: philipptempel/matlab-tooling (same history in iswunistuttgart/matlab-tooling),
#   Data/robots/IPAnema3-2_VLS.mat at commit 3cc48e4fa61154d5be19b111316cd400d2e6b43b
#   (blob 6f020b18b3c7f06d9caff7520e58530f3b0b305e; Winch_Positions = a_i, Platform_Anchors = b_i).
#   No publication is named in that header. Box platform 0.2552 x 0.131 x 0.995 m; frame long side along y.
# Convention (cdprkit): R = Rx(a)*Ry(b)*Rz(c) (XYZ angles, degrees in the workspace block);
#   l_i = || a_i - r - R b_i ||, a_i = anchor (world frame), b_i = platform point (platform frame), metres.
#   The source header states cable i runs from a_i to r + R*b_i (same point-anchor model); a_i, b_i themselves
#   do not depend on the Euler-angle convention.
#
# Workspace (no source gives bounds): chosen like ipanema3.yaml (WEK) - centre = centre of the anchors'
#   axis-aligned bounding box rounded to 2 decimals, x span 6, y span 5, +-20 deg about each axis:
#     bbox min (-6.230844, -8.624874, -1.004449), max (5.78576, 7.719824, 2.847654)
#     centre (-0.222542, -0.452525, 0.9216025) -> (-0.22, -0.45, 0.92)
#   The paper's 4 m z span does not apply here: the frame is 3.852103 m high and this platform is about 1 m tall,
#   so platform points would leave the anchors' hull by up to 0.62 m. The z span is therefore reduced to 2.4 m
#   (z [-0.28, 2.12]); then (sampled poses) r stays >= 0.68 m and every platform point >= 0.17 m inside the
#   convex hull of the anchors.
name: ipanema3-vls
description: "IPAnema 3 (Fraunhofer IPA) VLS configuration (IPAnema 3.2), 8 cables, not crossed"
source: "philipptempel/matlab-tooling @ 3cc48e4fa61154d5be19b111316cd400d2e6b43b, Data/robots/IPAnema3-2_VLS.mat (via cdprkit shared/robots/ipanema3_VLS_tempel.yaml)"
frame: world
cables:
  - name: cable_1
    anchor: [-5.219609, 7.091285, 2.805699]
    platform: [-0.1276, 0.0655, 0.495]
  - name: cable_2
    anchor: [5.534719, 6.851315, 2.82745]
    platform: [0.1276, 0.0655, 0.495]
  - name: cable_3
    anchor: [5.109806, -8.624874, 2.847654]
    platform: [0.1276, -0.0655, 0.495]
  - name: cable_4
    anchor: [-5.677888, -8.400554, 2.793381]
    platform: [-0.1276, -0.0655, 0.495]
  - name: cable_5
    anchor: [-6.230844, 7.369744, -1.004449]
    platform: [-0.1276, 0.0655, -0.5]
  - name: cable_6
    anchor: [5.78576, 7.719824, -0.9644]
    platform: [0.1276, 0.0655, -0.5]
  - name: cable_7
    anchor: [5.319483, -8.396185, -0.954164]
    platform: [0.1276, -0.0655, -0.5]
  - name: cable_8
    anchor: [-5.847512, -8.003737, -0.983241]
    platform: [-0.1276, -0.0655, -0.5]
workspace:
  position_min: [-3.22, -2.95, -0.28]
  position_max: [2.78, 2.05, 2.12]
  rotation_min_deg: [-20.0, -20.0, -20.0]
  rotation_max_deg: [20.0, 20.0, 20.0]
