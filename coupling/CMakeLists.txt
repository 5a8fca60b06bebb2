# millsim_coupling: Eq. 7 rates from dem::Spectrum, confidence intervals, fitting of the
# material constants (NLopt), DEM -> PBM refresh loop. Plain structs in, plain structs out.
add_library(millsim_coupling rates.cpp fit.cpp refresh.cpp)
millsim_target_defaults(millsim_coupling)
target_link_libraries(millsim_coupling PRIVATE NLopt::nlopt)
# Only the header dem/spectrum.hpp is used (through the include root); link millsim_dem when
# it exists so that consumers get its usage requirements too.
if(TARGET millsim_dem)
  target_link_libraries(millsim_coupling PUBLIC millsim_dem)
endif()
