# The stages of the assistant's cycle (src/assist/*.hpp, internal to the module) are tested alone too.
target_include_directories(${exe} PRIVATE ${PROJECT_SOURCE_DIR}/src/assist)
