# Every examples/<story>.cpp is one program, built with native optimisation.
file(GLOB PARALLAX_EXAMPLE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src ${PARALLAX_EXAMPLE_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE parallax::parallax)
    target_compile_options(${name} PRIVATE ${PARALLAX_WARNINGS} ${PARALLAX_FAST_FLAGS})
endforeach()
# Under mpirun the two study programs shard their runs over the ranks and train_navigation and
# train_view_synthesis train data-parallel, when MPI is there (each initialises MPI only when mpirun started it, so the same
# binary runs alone as before).
if(TARGET parallax::mpi)
    foreach(name reproduce_navigation reproduce_view_synthesis train_navigation train_view_synthesis)
        target_link_libraries(${name} PRIVATE parallax::mpi)
        target_compile_definitions(${name} PRIVATE PARALLAX_EXAMPLES_MPI=1)
    endforeach()
endif()

# The study programs' resume (and the navigation one's shard split), end to end (seconds each), and
# the programs refusing bad configurations before they write anything (tests/examples/bad_config_test.sh).
if(PARALLAX_BUILD_TESTS)
    add_test(NAME reproduce_navigation_resume
             COMMAND sh ${PROJECT_SOURCE_DIR}/scripts/check_reproduce_navigation.sh ${CMAKE_BINARY_DIR})
    add_test(NAME reproduce_view_synthesis_resume
             COMMAND sh ${PROJECT_SOURCE_DIR}/scripts/check_reproduce_view_synthesis_resume.sh ${CMAKE_BINARY_DIR})
    add_test(NAME examples_bad_config COMMAND bash ${PROJECT_SOURCE_DIR}/tests/examples/bad_config_test.sh ${CMAKE_CURRENT_BINARY_DIR})
    if(TARGET parallax::mpi)  # data-parallel training on 2 ranks against 1 process, and its resume
        add_test(NAME train_view_synthesis_mpi COMMAND sh ${PROJECT_SOURCE_DIR}/scripts/check_view_synthesis_mpi.sh ${CMAKE_BINARY_DIR})
        add_test(NAME train_navigation_mpi COMMAND sh ${PROJECT_SOURCE_DIR}/scripts/check_navigation_mpi.sh ${CMAKE_BINARY_DIR})
        set_tests_properties(train_view_synthesis_mpi train_navigation_mpi PROPERTIES TIMEOUT 300)
    endif()
endif()

# Each example answers --help (exit 0, its options with defaults) and refuses a mistyped option.
if(PARALLAX_BUILD_TESTS)
    find_package(Python3 COMPONENTS Interpreter QUIET)
    if(Python3_Interpreter_FOUND)
        foreach(src ${PARALLAX_EXAMPLE_SOURCES})
            get_filename_component(name ${src} NAME_WE)
            add_test(NAME help_${name} COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tests/help/run.py example $<TARGET_FILE:${name}>
                WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
        endforeach()
    endif()
endif()
