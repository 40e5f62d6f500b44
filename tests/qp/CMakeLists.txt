# The qp tests replay the closed-loop MPC benchmark sequences (mpc/benchmark_problem.hpp) too.
target_link_libraries(${exe} PRIVATE safeteleop::mpc)
