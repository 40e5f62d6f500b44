# Lays out the web root (cmake -P): -DSRC=<repo>/web -DDEPS=<node_modules> -DOUT=<build>/web
#   OUT/index.html, main.js, style.css            from SRC
#   OUT/vendor/three/three.module.js, three.core.js, LICENSE, addons/...   from DEPS/three (npm)
# Only files that changed are copied. Without DEPS/three the page cannot load: a warning says so
# (scripts/web-deps.sh installs it; `safeteleop serve` refuses to start without it).
file(MAKE_DIRECTORY ${OUT})
foreach(f index.html main.js style.css)
  configure_file(${SRC}/${f} ${OUT}/${f} COPYONLY)
endforeach()
set(three ${DEPS}/three)
if(NOT EXISTS ${three}/build/three.module.js)
  message(WARNING "three.js not found in ${DEPS}: run scripts/web-deps.sh <build dir>")
  return()
endif()
foreach(f build/three.module.js build/three.core.js LICENSE)
  get_filename_component(name ${f} NAME)
  configure_file(${three}/${f} ${OUT}/vendor/three/${name} COPYONLY)
endforeach()
foreach(f controls/OrbitControls.js geometries/ConvexGeometry.js math/ConvexHull.js)
  configure_file(${three}/examples/jsm/${f} ${OUT}/vendor/three/addons/${f} COPYONLY)
endforeach()
