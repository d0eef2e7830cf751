# The TeViR reward of one synchronised set of camera frames, published by tevir-cell.
# On the wire (rmw_cyclonedds) this is tevir_msgs::msg::dds_::Reward_ (idl/ros2/ros2_interfaces.idl).

# status: tevir's StatusCode (docs/protocol.md)
uint8 STATUS_OK=0
uint8 STATUS_BAD_IMAGE=1
uint8 STATUS_MISSING_VIEW=2
uint8 STATUS_STEP_OUT_OF_ORDER=3
uint8 STATUS_UNKNOWN_EPISODE=4
uint8 STATUS_EPISODE_ENDED=5
uint8 STATUS_BAD_VALUE=6
uint8 STATUS_TOO_LARGE=7
uint8 STATUS_BUSY=8
uint8 STATUS_PLAN_FAILED=9
uint8 STATUS_INTERNAL=10

std_msgs/Header header  # the synchronised set's header (its latest frame's stamp)
string source           # the cell's tevir source
uint64 episode
uint32 step
uint8 status
string message          # empty when OK, else what was wrong
float64 total           # dist + prog + expl (0 unless OK)
float64 dist
float64 prog
float64 expl
uint32 h_star
uint32 m                # M_t before this step's update
