// Internal: the assist::Assistant behind the runner's Controller interface.
#include <string>

#include "runner_controller.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/io/scenario.hpp"

namespace safeteleop::io::detail {

std::unique_ptr<Controller> make_assistant_controller(const assist::Options& options) {
  // The assistant implementation (src/assist/) is not in this build yet: only `none` can be flown.
  throw InvalidArgument(std::string("assist.method: the assistant implementation is not built in this "
                                    "version; only 'none' is available (got ") +
                        method_name(options.method) + ")");
}

}  // namespace safeteleop::io::detail
