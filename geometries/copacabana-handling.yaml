# COPacabana (ISW, University of Stuttgart), handling configuration, 8 cables. Fully constrained and crossed:
# four anchors near z = 2.75 m go to the platform's lower points, four near z = -0.51 m to its upper ones;
# a 0.44 x 0.43 x 1.0 m platform.
#
# Numbers: copied verbatim from cdprkit shared/robots/copacabana_handling_tempel.yaml (original source:
#   philipptempel/matlab-tooling @ 3cc48e4fa61154d5be19b111316cd400d2e6b43b, Data/robots/COPacabana_Handling.mat,
#   Winch_Positions and Platform_Anchors; WireX's COPacabana_Handling.wcrfx has other numbers, another
#   calibration or frame). Numbering: cable_1..cable_8 = the source's cables 1..8. Pulleys (radius 0.035 m)
#   and the source's cable length offsets are not modelled: the anchors are the winch positions.
# Convention (cdprkit): R = Rx(a)*Ry(b)*Rz(c) (XYZ angles); l_i = || a_i - r - R b_i ||, metres.
#
# Workspace (the source gives none; its initial position is the origin): the anchors' innermost
#   coordinates bound a box x [-1.52, 1.99], y [-0.84, 1.04], z [-0.51, 2.64]; the platform points lie within
#   0.22 m (x, y) and 0.51 m (z) of its origin. Box: x [-0.75, 1.25], y [-0.35, 0.45], z [0.4, 1.6], ±10 deg
#   about each axis. Check (20,000 sampled poses and the box corners, by hand with cdprkit's inverse
#   kinematics): every platform point stays inside that box at least 0.42 m from its x sides, 0.16 m from its
#   y sides, 0.36 m above the lower anchors and 0.49 m below the lowest upper anchor.
name: copacabana-handling
description: "COPacabana (ISW Stuttgart), handling configuration, 8 cables, crossed"
source: "philipptempel/matlab-tooling @ 3cc48e4fa61154d5be19b111316cd400d2e6b43b, Data/robots/COPacabana_Handling.mat (via cdprkit shared/robots/copacabana_handling_tempel.yaml)"
frame: world
cables:
  - name: cable_1
    anchor: [1.99418086, 1.316656894, 2.861439329]
    platform: [0.143086934, 0.213943386, -0.498336365]
  - name: cable_2
    anchor: [2.295983876, -1.226243901, 2.67113063]
    platform: [0.148138897, -0.216170786, -0.505120383]
  - name: cable_3
    anchor: [-1.815581445, -1.273729021, 2.642692891]
    platform: [-0.15194772, -0.217506987, -0.504732381]
  - name: cable_4
    anchor: [-1.524238064, 1.280398576, 2.843984659]
    platform: [-0.145632114, 0.215840117, -0.496407161]
  - name: cable_5
    anchor: [2.211322243, 1.042472342, -0.510948575]
    platform: [0.221351956, 0.146851621, 0.498336365]
  - name: cable_6
    anchor: [2.548969091, -0.864336659, -0.507523155]
    platform: [0.220811692, -0.153403549, 0.495611608]
  - name: cable_7
    anchor: [-1.61083713, -0.837796963, -0.512831717]
    platform: [-0.221351956, -0.146851621, 0.497401195]
  - name: cable_8
    anchor: [-1.521201378, 1.075073366, -0.507729621]
    platform: [-0.221351956, 0.152937758, 0.498703867]
workspace:
  position_min: [-0.75, -0.35, 0.4]
  position_max: [1.25, 0.45, 1.6]
  rotation_min_deg: [-10.0, -10.0, -10.0]
  rotation_max_deg: [10.0, 10.0, 10.0]
