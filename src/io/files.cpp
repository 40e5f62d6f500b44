// Whole-file text I/O: see include/safeteleop/io/files.hpp.
#include "safeteleop/io/files.hpp"

#include <filesystem>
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

std::string read_input_file(const std::string& path, std::size_t max_bytes, const std::string& what) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw InvalidArgument(path + ": is a directory, not a " + what + " file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InvalidArgument(path + ": cannot open the " + what + " file");
  std::string text(max_bytes + 1, '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  if (in.bad()) throw InvalidArgument(path + ": cannot read the " + what + " file");
  text.resize(static_cast<std::size_t>(in.gcount()));
  if (text.size() > max_bytes) {
    throw InvalidArgument(path + ": the file has more bytes than a " + what + " may (" +
                          std::to_string(max_bytes) + ")");
  }
  return text;
}

}  // namespace safeteleop::io
