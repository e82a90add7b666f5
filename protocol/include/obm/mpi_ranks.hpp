#pragma once
// obm::sdk::Ranks on an MPI communicator (header only, so that the SDK itself
// does not depend on MPI; include it from a participant built with MPI).
#include <mpi.h>

#include <cstdint>
#include <cstdlib>

#include "obm/ranks.hpp"

namespace obm::sdk {

class MpiRanks final : public Ranks {
 public:
  explicit MpiRanks(MPI_Comm communicator = MPI_COMM_WORLD) : communicator_(communicator) {
    MPI_Comm_rank(communicator_, &rank_);
    MPI_Comm_size(communicator_, &size_);
  }
  int rank() const override { return rank_; }
  int size() const override { return size_; }
  void broadcast(std::vector<unsigned char>& bytes) override {
    std::uint64_t length = bytes.size();
    MPI_Bcast(&length, 1, MPI_UINT64_T, 0, communicator_);
    bytes.resize(length);
    if (length > 0) MPI_Bcast(bytes.data(), static_cast<int>(length), MPI_UNSIGNED_CHAR, 0, communicator_);
  }
  [[noreturn]] void abort(int status) override {
    MPI_Abort(communicator_, status);
    std::_Exit(status);  // MPI_Abort does not return; this satisfies [[noreturn]]
  }

 private:
  MPI_Comm communicator_;
  int rank_ = 0, size_ = 1;
};

}  // namespace obm::sdk
