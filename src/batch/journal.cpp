// DIR/journal.jsonl: a line per unit done or failed, each written whole and synced.
#include "pave/batch.hpp"

#include <nlohmann/json.hpp>

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <fstream>
#include <iterator>
#include <unistd.h>

namespace pave {

std::string journalLine(const JournalEntry& e) {
  nlohmann::json j;
  j["id"] = e.id;
  j["status"] = e.done ? "done" : "failed";
  if (!e.done) j["reason"] = e.reason;
  nlohmann::json outputs = nlohmann::json::object();
  for (const auto& [file, sum] : e.outputs) outputs[file] = sum;
  j["outputs"] = outputs;
  return j.dump();
}

JournalEntry journalEntry(const std::string& line) {
  try {
    const nlohmann::json j = nlohmann::json::parse(line);
    JournalEntry e;
    e.id = j.at("id").get<std::string>();
    const std::string status = j.at("status").get<std::string>();
    if (status != "done" && status != "failed") throw Error("status is " + status);
    e.done = status == "done";
    if (j.contains("reason")) e.reason = j["reason"].get<std::string>();
    for (const auto& [name, sum] : j.at("outputs").items())
      e.outputs.emplace_back(name, sum.get<std::string>());
    return e;
  } catch (const nlohmann::json::exception&) {
    throw Error("not a journal entry");
  } catch (const Error&) {
    throw Error("not a journal entry");
  }
}

std::vector<JournalEntry> readJournal(const std::filesystem::path& file) {
  std::vector<JournalEntry> out;
  std::ifstream in(file, std::ios::binary);
  if (!in) return out; // no journal: nothing done yet
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::size_t begin = 0, number = 0;
  while (begin < text.size()) {
    const std::size_t end = text.find('\n', begin);
    const bool whole = end != std::string::npos; // every line is written with its newline at once
    const std::string line = text.substr(begin, whole ? end - begin : std::string::npos);
    begin = whole ? end + 1 : text.size();
    ++number;
    if (line.empty()) continue;
    try {
      out.push_back(journalEntry(line));
    } catch (const Error& e) {
      if (!whole) break; // the last line, torn by a kill while it was written: left out
      throw Error("batch", file.string(), "line " + std::to_string(number), e.message());
    }
  }
  return out;
}

void appendJournal(const std::filesystem::path& file, const JournalEntry& entry) {
  const std::string line = journalLine(entry) + "\n";
  const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0)
    throw Error("batch", file.string(), {}, std::string("cannot open the journal: ") + std::strerror(errno));
  std::size_t written = 0;
  while (written < line.size()) {
    const ssize_t n = ::write(fd, line.data() + written, line.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = errno;
      ::close(fd);
      throw Error("batch", file.string(), {}, std::string("cannot write the journal: ") + std::strerror(err));
    }
    written += static_cast<std::size_t>(n);
  }
  ::fsync(fd);
  ::close(fd);
}

} // namespace pave
