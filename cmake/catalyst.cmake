# ParaView Catalyst (legacy API of Debian's ParaView 5.11, paraview-dev): sets SPH_HAVE_CATALYST.
#
# ParaView's exported VTK targets name imported targets of other packages in their link
# interfaces (Freetype::Freetype, X11::X11, GLEW::GLEW, LibXml2::LibXml2, hdf5::hdf5,
# Boost::boost, NetCDF::NetCDF) without finding them: without those targets the configure step
# passes and generation fails. So they are found first, and under AUTO a missing one turns
# Catalyst off with a message instead of breaking the build (shared/COMPONENTS.md has the recipe;
# jobs/setup.sh --catalyst installs what it needs).
set(SPH_HAVE_CATALYST OFF)
set(SPH_CATALYST_WHY "")
if(NOT SPH_ENABLE_CATALYST STREQUAL "OFF")
  # Found by hand first: NetCDF's find module lives in ParaView's package folder.
  find_path(SPH_PARAVIEW_CMAKE_DIR NAMES paraview-config.cmake ParaViewConfig.cmake
    PATH_SUFFIXES cmake/paraview-5.11 lib/cmake/paraview-5.11
                  lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/paraview-5.11)
  if(NOT SPH_PARAVIEW_CMAKE_DIR AND NOT ParaView_DIR)
    set(SPH_CATALYST_WHY "ParaViewConfig.cmake not found (apt-get install --no-install-recommends paraview-dev)")
  else()
    if(NOT ParaView_DIR)
      set(ParaView_DIR ${SPH_PARAVIEW_CMAKE_DIR} CACHE PATH "ParaView's CMake package folder")
    endif()
    find_package(Freetype QUIET)
    find_package(X11 QUIET)
    find_package(GLEW QUIET)
    find_package(LibXml2 QUIET)
    # Parallel HDF5 stays the one the io layer links (libnetcdf-dev pulls in the serial one).
    find_package(HDF5 QUIET COMPONENTS C HL)
    find_package(Boost QUIET)
    set(_sph_module_path ${CMAKE_MODULE_PATH})
    list(APPEND CMAKE_MODULE_PATH ${ParaView_DIR}/vtk)
    find_package(NetCDF QUIET)
    set(CMAKE_MODULE_PATH ${_sph_module_path})
    set(_sph_missing "")
    foreach(t Freetype::Freetype X11::X11 GLEW::GLEW LibXml2::LibXml2 hdf5::hdf5 Boost::boost
              NetCDF::NetCDF)
      if(NOT TARGET ${t})
        list(APPEND _sph_missing ${t})
      endif()
    endforeach()
    if(_sph_missing)
      string(REPLACE ";" ", " _sph_missing "${_sph_missing}")
      set(SPH_CATALYST_WHY "ParaView's VTK targets need ${_sph_missing} (apt-get install "
                           "--no-install-recommends libglew-dev libnetcdf-dev libfreetype-dev "
                           "libx11-dev libxml2-dev libboost-dev)")
      string(REPLACE ";" "" SPH_CATALYST_WHY "${SPH_CATALYST_WHY}")
    else()
      find_package(ParaView QUIET COMPONENTS Catalyst PythonCatalyst)
      if(ParaView_FOUND)
        set(SPH_HAVE_CATALYST ON)
      else()
        set(SPH_CATALYST_WHY "find_package(ParaView COMPONENTS Catalyst PythonCatalyst) failed")
      endif()
    endif()
  endif()
  if(NOT SPH_HAVE_CATALYST AND SPH_ENABLE_CATALYST STREQUAL "ON")
    message(FATAL_ERROR "SPH_ENABLE_CATALYST=ON but ParaView Catalyst is not usable: ${SPH_CATALYST_WHY}")
  endif()
endif()
# For the feature summary.
if(SPH_HAVE_CATALYST)
  set(SPH_CATALYST_NOTE ", ParaView ${ParaView_VERSION}")
elseif(SPH_CATALYST_WHY)
  set(SPH_CATALYST_NOTE ": ${SPH_CATALYST_WHY}")
else()
  set(SPH_CATALYST_NOTE "")
endif()
