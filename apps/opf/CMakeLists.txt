vvc_add_app(opf SOURCES main.cpp DEPS vvc::opf vvc::grid CLI11::CLI11)
