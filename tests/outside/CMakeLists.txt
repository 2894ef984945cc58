# rfdi_cyclone (rfdi_cyclone.c): an outside reader and writer of rfdi's topics over Eclipse Cyclone
# DDS (Debian's cyclonedds-dev; its idlc is in cyclonedds-tools). The C types are generated here at
# build time by Cyclone's idlc from the same idl/rfdi.idl as the services' Fast DDS types
# (build/tests/outside/rfdi.{c,h}; nothing generated is committed). The system tests that use it
# are tests/system/outside_test.cc.
enable_language(C)
find_package(CycloneDDS REQUIRED)
# Every type of the IDL is final (no extensibility annotation): XCDR1 on the wire, as Fast DDS 2.9
# writes it. The warning that the default may one day become appendable is for IDLs that rely on it.
idlc_generate(TARGET rfdi_cyclone_types FILES ${CMAKE_SOURCE_DIR}/idl/rfdi.idl
              WARNINGS no-implicit-extensibility)
add_executable(rfdi_cyclone rfdi_cyclone.c)
set_target_properties(rfdi_cyclone PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON)
target_link_libraries(rfdi_cyclone PRIVATE rfdi_cyclone_types CycloneDDS::ddsc)
