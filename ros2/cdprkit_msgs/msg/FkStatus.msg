# The outcome of one forward-kinematics solve by cdprkit: one message per input sample, at its
# log time, also for samples without a pose. Statuses and what they prove: cdprkit docs/interval.md.
# Numbers a method does not give (a non-interval method, a sample without a pose) are NaN.

std_msgs/Header header            # stamp: the input sample's; frame_id: the geometry's frame

float64[3] position_min           # enclosure of the platform position (proven where certified), metres
float64[3] position_max
float64 rotation_max_angle_deg    # rotation enclosure: largest angle between the reported and any enclosed orientation, degrees
float64 enclosure_width           # widest side of the position enclosure, metres
float64 tolerance                 # cable-length tolerance the solver used, metres
float64 max_cable_residual        # max over the cables of |length at the pose - measured length|, metres
float64 solve_time_us             # solve time of this sample, microseconds
int32 boxes                       # boxes processed (interval methods); -1 for other methods
int32 iterations                  # iterations (iterative methods); -1 for other methods
bool certified                    # the status proves the pose (unique)
bool injective                    # injectivity also proven: at most one pose for every exact length vector within the tolerance
bool has_pose                     # a pose was published for this sample

float64[] cable_residuals         # |length at the pose - measured length| per cable, in the geometry's order, metres

string status                     # unique, multiple, none, undecided, inconsistent, invalid_input, ...
string worst_cable                # the cable with the largest residual ('' without a pose)
string method                     # certified, nn-interval, interval, lm, nn
string start                      # where the search started: network or neighbours (tracking)
string message                    # why a sample has no pose ('' when it has one)
