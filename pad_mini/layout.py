"""Facts about OGBench cube-single that need no simulator: names, tasks, the 28-d layout."""

DATASETS = ("cube-single-play-v0", "cube-single-noisy-v0")
TASK_IDS = (1, 2, 3, 4, 5)
TASK_NAMES = {1: "task1_horizontal", 2: "task2_vertical1", 3: "task3_vertical2",
              4: "task4_diagonal1", 5: "task5_diagonal2"}
OBS_DIM, ACTION_DIM = 28, 5
FPS = 20  # the env runs at 20 Hz: one step is 0.05 s (its control_timestep)
SUCCESS_RADIUS_M = 0.04  # cube centre within 4 cm of the target (0.4 in observation units)

# The 28-d observation (OGBench ``cube_env.py``; xyz are ``(p - [0.425, 0, 0]) * 10``).
OBS_LAYOUT = {
    "joint_pos": slice(0, 6), "joint_vel": slice(6, 12), "effector_xyz": slice(12, 15),
    "effector_yaw_cos_sin": slice(15, 17), "gripper_opening": slice(17, 18),
    "gripper_contact": slice(18, 19), "cube_xyz": slice(19, 22), "cube_quat": slice(22, 26),
    "cube_yaw_cos_sin": slice(26, 28),
}
ARM_DIMS = slice(0, 19)    # everything about the robot
CUBE_DIMS = slice(19, 28)  # everything about the cube: what success is judged on
CUBE_XYZ = OBS_LAYOUT["cube_xyz"]
EFFECTOR_XYZ = OBS_LAYOUT["effector_xyz"]
CONTACT = OBS_LAYOUT["gripper_contact"].start
