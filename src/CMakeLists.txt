# One library per module; the order follows the allowed dependencies of DESIGN.md section 1.
add_subdirectory(core)
add_subdirectory(robot)
add_subdirectory(perception)
add_subdirectory(planning)
add_subdirectory(grasp)
add_subdirectory(eval)
add_subdirectory(calib)
add_subdirectory(sim)
