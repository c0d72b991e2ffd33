packetgrid_module(report SOURCES figures.cpp PUBLIC packetgrid::core)
