"""Column layouts of the kernel's arrays (shared by the numba kernel and the Python wrappers).

The kernel works on plain float64 arrays; these integer constants name their columns. numba reads
module-level integers as compile-time constants.
"""

from __future__ import annotations

# --- world parameter vector (built from a World by simulator.sim.world_params) ------------------------
P_W = 0  # arena width (mm)
P_H = 1  # arena height (mm)
P_R = 2  # robot radius
P_TR = 3  # target radius
P_HEAD = 4  # gripper head (grasp point) ahead of the centre
P_PALM = 5  # inner face of the palm bar (= head - finger_length / 2)
P_TIP = 6  # finger tips (= head + finger_length / 2)
P_THICK = 7  # finger / palm thickness
P_OPEN = 8  # inner opening of the open fingers
P_TOL = 9  # grasp tolerance along x
P_WGM = 10  # wall-grasp margin
P_BO_MM = 11  # pick-up back-off distance
P_BO_N = 12  # pick-up back-off steps
P_PU_LOWER = 13  # pick-up: lower steps
P_PU_CLOSE = 14  # pick-up: close steps
P_PU_RAISE = 15  # pick-up: raise steps
P_RE_LOWER = 16  # release: lower steps
P_RE_OPEN = 17  # release: open steps
P_RE_RAISE = 18  # release: raise steps
P_SN_KIND = 19  # sensor noise: 0 none, 1 uniform, 2 gaussian, 3 measured (the IR tables' per-pose sd)
P_SN_AMP = 20  # uniform half-width / gaussian sd, x sensors.noise_scale; measured: sensors.noise_scale
P_DBIN = 21  # distance binning: 0 nearest, 1 floor
P_ABIN = 22  # angle binning: 0 nearest, 1 floor
P_MN_KIND = 23  # motor noise: 0 none, 1 uniform, 2 gaussian, 3 table
P_MN_AMP = 24
P_THRESH = 25  # controller trigger threshold
P_NEAR = 26  # fitness term: near (mm)
P_FRONT = 27  # fitness term: in front (deg)
P_START_CLR = 28  # robot start clearance from walls
P_SPAWN_WALL = 29  # target spawn clearance from walls
P_SPAWN_ROBOT = 30  # target spawn clearance from the robot
P_GAIN_JIT = 31  # sensors.gain_jitter j: each epoch, sensor k's reading x a gain drawn in U(1 - j, 1 + j); 0 off
P_DELAY = 32  # controller.action_delay_ms / 100 ms: the share of a step driven by the previous command; 0 off
P_TARGET_ON = 33  # 1 if the world has a target (target.present)
P_GRIPPER_ON = 34  # 1 if the gripper's procedures run (gripper.present); 0: the triggers are ignored
N_PARAMS = 35

# --- per-robot state ---------------------------------------------------------------------------------
S_X = 0  # robot centre (mm, world frame)
S_Y = 1
S_H = 2  # heading, radians CCW from +x, in [0, 2 pi)
S_TX = 3  # target centre (follows the gripper head while held)
S_TY = 4
S_HOLD = 5  # 1 while the gripper holds the target
S_PROC = 6  # running procedure: 0 none, 1 pick-up, 2 release
S_PSTEP = 7  # steps of the procedure done
S_CONTACT = 8  # 1 while in wall contact (the last move attempt was refused)
S_OUTSIDE = 9  # targets released outside the arena this epoch
S_SPAWNS = 10  # targets placed this epoch (1 at the start, +1 per target released outside or displaced)
S_STEP = 11  # steps done this epoch
S_C = 12  # cos(heading), kept with the heading
S_S = 13  # sin(heading)
S_PREV_L = 14  # the previous step's motor states (the delayed command); -1: stopped (epoch start, procedure)
S_PREV_R = 15
S_IR_MAX = 16  # the highest IR reading (0..1) of the last observation (the one the controller reads next)
S_GAIN = 17  # S_GAIN .. S_GAIN + 7: the epoch's sensor gains (sensors.gain_jitter; unused when it is 0)
S_VAR = 25  # S_VAR .. S_VAR + 7: scratch of sense(): the summed variance of the readings (measured noise)
N_STATE = 33

PROC_NONE = 0
PROC_PICKUP = 1
PROC_RELEASE = 2

# --- per-step information ----------------------------------------------------------------------------
I_GAP = 0  # target surface to body surface (mm); NaN while held
I_BEARING = 1  # direction of the target centre, deg CCW from the heading in (-180, 180]; NaN while held
I_NEAR = 2  # 1 if the target is on the floor within near_mm
I_FRONT = 3  # 1 if near and |bearing| <= front_deg
I_GRASPABLE = 4  # 1 if a pick-up started now would grip the target (noise-free geometry)
I_PROXIMITY = 5  # max(0, 1 - gap / near_mm) for a target on the floor, else 0
I_BLOCKED = 6  # 1 if this step's move was refused (wall)
I_BUSY = 7  # 1 if a procedure ran this step (the controller's action was ignored)
I_HOLD = 8  # 1 if holding at the end of the step
I_SPEED = 9  # V: mean of the two wheels' |commanded speed| / the table's highest |speed| (0 in a procedure)
I_SPEED_DIFF = 10  # dv: |left - right| / (2 x the highest |speed|), 0..1 (0 in a procedure)
I_IR_MAX = 11  # i: the highest of s0..s7 in the observation read at the start of the step
I_AVOIDANCE = 12  # V (1 - sqrt(dv)) (1 - i): Floreano & Mondada's per-step fitness
N_INFO = 13

# --- accumulators (per robot and epoch): the 8 event counts, then --------------------------------------
A_NEAR = 8
A_FRONT = 9
A_GRASPABLE = 10
A_HOLDING = 11
A_PROXIMITY = 12
A_BLOCKED = 13
A_BUSY = 14
A_SPEED = 15  # the obstacle-avoidance task (Floreano & Mondada 1994), per step: V, the wheels' mean |speed|
A_SPEED_DIFF = 16  # dv, |left - right| / 2 (speeds normalised by the table's highest |speed|, so 0..1)
A_IR_MAX = 17  # i, the highest IR reading of the observation the step's command was computed from
A_AVOIDANCE = 18  # V (1 - sqrt(dv)) (1 - i)
N_ACC = 19

ACC_TERMS: tuple[str, ...] = (
    "near_steps",
    "front_steps",
    "graspable_steps",
    "holding_steps",
    "proximity_sum",
    "blocked_steps",
    "busy_steps",
    "wheel_speed_sum",
    "wheel_difference_sum",
    "ir_max_sum",
    "avoidance_sum",
)
"""Names of the accumulator columns after the event counts (A_NEAR ... A_AVOIDANCE)."""

# --- pick-up outcomes --------------------------------------------------------------------------------
OUT_WALL = 0  # the footprint is over a wall: wall grasp
OUT_KNOCK = 1  # the lowered fingers or palm land on the target: displaced
OUT_SUCCESS = 2  # gripped
OUT_BADLY = 3  # the target is in the slot but not well placed: closing knocks it away
OUT_NOTHING = 4  # nothing in reach

N_OBS = 9  # 8 IR sensors + the optical barrier
N_SENSORS = 8
