"""Facts of Meta-World's Sawyer scene that the config-time benchmark (`cowvla.benchmarks.metaworld`)
and the simulator side (`cowvla.benchmarks.metaworld_sim`) both read; it imports nothing."""

ACTION_DIM = 4
GRIPPER_OPEN = -1.0
STATES_PER_SEED = 50  # metaworld.MT1 samples 50 tasks (object and goal positions) per seed
SPLIT_STATES = {"eval": 0, "validation": STATES_PER_SEED}  # first initial state of each split
# The cameras of Meta-World's Sawyer scene (metaworld/assets/objects/assets/xyz_base.xml).
CAMERAS = ("corner", "corner2", "corner3", "corner4", "topview", "gripperPOV", "behindGripper")
MAX_IMAGE_SIZE = 480  # Meta-World's own render size; frames are square
MIN_IMAGE_SIZE = 16
STATE_NAMES = ["ee_x", "ee_y", "ee_z", "gripper"]
# Meta-World's 39-D observation as entities for `state_bc`: the hand (position, gripper), two
# object slots (position, quaternion; zeros where a task has one), the same of the previous
# step, then the goal position.
STATE_SEGMENTS = (("hand", 1, 4), ("objects", 2, 7), ("previous_hand", 1, 4), ("previous_objects", 2, 7), ("goal", 1, 3))
ROBOT_TYPE = "sawyer"
