// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Atomic file replacement: write to a temporary file in the target's directory, flush it to disk,
/// then rename it over the target. Readers of the target see the old file or the new one, never a
/// partial write; on any error the temporary file is removed and the target is untouched.

#include <filesystem>
#include <string_view>

namespace pointkit {

/// A file being written atomically. Bytes go to a temporary file next to `target` (same
/// directory, hence same file system, so the final rename is atomic). commit() flushes, fsyncs
/// and renames; destroying the writer without commit() removes the temporary file.
/// Throws IoError (naming the file) when the temporary file cannot be created, written or renamed.
class AtomicFileWriter {
  public:
    explicit AtomicFileWriter(std::filesystem::path target);
    ~AtomicFileWriter();
    AtomicFileWriter(const AtomicFileWriter&) = delete;
    AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;

    /// Appends `bytes` to the temporary file.
    void write(std::string_view bytes);
    /// Flushes, fsyncs and renames the temporary file over the target. Call at most once.
    void commit();

    /// The temporary file's path (for diagnostics and tests).
    [[nodiscard]] const std::filesystem::path& temp_path() const { return temp_; }

  private:
    void discard() noexcept;

    std::filesystem::path target_;
    std::filesystem::path temp_;
    int fd_ = -1;
    bool committed_ = false;
};

/// Replaces `target` with `bytes` atomically (see AtomicFileWriter).
void write_file_atomically(const std::filesystem::path& target, std::string_view bytes);

}  // namespace pointkit
