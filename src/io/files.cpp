// Whole-file text I/O: see include/safeteleop/io/files.hpp.
#include "safeteleop/io/files.hpp"

#include <fstream>
#include <sstream>

#include "safeteleop/core/error.hpp"

namespace safeteleop::io {

void write_text_file(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw InvalidArgument(path + ": cannot open for writing");
  out << text;
  if (!out) throw InvalidArgument(path + ": write failed");
}

std::string read_text_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InvalidArgument(path + ": cannot be read");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace safeteleop::io
