# One static library per module; dependency arrows point one way:
# core <- pem, grid <- control <- sim <- net, report <- apps.
add_subdirectory(core)
add_subdirectory(pem)
add_subdirectory(grid)
add_subdirectory(control)
add_subdirectory(report)
add_subdirectory(sim)
add_subdirectory(net)
