vvc_add_app(powerflow SOURCES main.cpp DEPS vvc::grid CLI11::CLI11)
