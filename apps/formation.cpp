// The `formation` command; its command line and commands are in formation_app.cpp.

#include "formation_app.hpp"

int main(int argc, char** argv) { return formation::app::main(argc, argv); }
