packetgrid_module(phasor
    SOURCES ac_grid_dynamics.cpp dyr_reader.cpp dynamic_models.cpp dyr_parameter_tables.cpp
            transient_simulation.cpp
            detail/simulation_impl.cpp detail/network.cpp detail/plant_init.cpp
            models/control_blocks.cpp models/model_support.cpp
    PUBLIC packetgrid::grid
    PRIVATE fmt::fmt SuiteSparse::KLU)
