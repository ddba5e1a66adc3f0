# The Python extension module: the package mpc (mpc/__init__.py) with the
# compiled mpc._mpc, laid out in the build tree as <build>/python/mpc so that
# PYTHONPATH=<build>/python imports it, and installed into MPC_PYTHON_SITE.

# NO_EXTRAS: no link-time optimisation (minutes of serial LTRANS for a
# binding layer); the symbols stay hidden all the same.
pybind11_add_module(mpc_python NO_EXTRAS module.cpp planners_double.cpp planners_float.cpp)
set_target_properties(mpc_python PROPERTIES CXX_VISIBILITY_PRESET hidden)
target_link_libraries(mpc_python PRIVATE mpc::sim)
set(mpc_python_dir "${PROJECT_BINARY_DIR}/python/mpc")
set_target_properties(mpc_python PROPERTIES OUTPUT_NAME _mpc LIBRARY_OUTPUT_DIRECTORY "${mpc_python_dir}")
# Binding code compiles at -O2 whatever the preset: -O3 -march=native adds
# minutes for no gain at the Python call boundary.
target_compile_options(mpc_python PRIVATE -O2)
# configure_file re-copies it whenever the source changes (a configure dependency).
configure_file(mpc/__init__.py "${mpc_python_dir}/__init__.py" COPYONLY)

# Debian's interpreter searches <prefix>/lib/python3.X/dist-packages for
# prefix /usr/local: `cmake --install <build> --prefix /usr/local` makes
# `import mpc` work there.
set(MPC_PYTHON_SITE "lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages"
    CACHE STRING "Install directory of the Python package, relative to the prefix")
install(TARGETS mpc_python LIBRARY DESTINATION "${MPC_PYTHON_SITE}/mpc" COMPONENT mpc_Python)
install(FILES mpc/__init__.py DESTINATION "${MPC_PYTHON_SITE}/mpc" COMPONENT mpc_Python)
