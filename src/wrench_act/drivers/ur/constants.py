"""Numbers of the UR e-Series controller interface (RTDE and URScript) that both drivers use."""

# RTDE robot_mode / safety_mode / runtime_state values.
ROBOT_MODE_RUNNING = 7
SAFETY_MODE_NORMAL = 1
RUNTIME_PLAYING = 2

# forceMode: a task frame equal to the base frame, not transformed, every axis compliant.
FRAME_TYPE_NOT_TRANSFORMED = 2
BASE_FRAME = (0.0,) * 6
ALL_COMPLIANT = (1,) * 6

# servoL ignores its speed and acceleration arguments (URScript manual); they are passed as these.
SERVO_SPEED_UNUSED, SERVO_ACCELERATION_UNUSED = 0.5, 0.5
# The ranges the controller accepts for servoL's lookahead time (s) and gain; ur_rtde refuses values outside them,
# and the controller's servoj stops the program on them.
SERVO_LOOKAHEAD_RANGE_S = (0.03, 0.2)
SERVO_GAIN_RANGE = (100.0, 2000.0)

# The stream counts as silent once no new controller timestamp has arrived for this many driver periods: nothing is
# written then (a write on a dead link makes ur_rtde reconnect inside the call).
SILENT_CYCLES_BEFORE_HOLD = 1.5

# The script manual's pause after zero_ftsensor before the reading is used (s).
ZERO_FT_SETTLE_S = 0.02
