#pragma once
// A participant that runs on several processes (the ranks of an MPI job).
// Only rank 0 is on the bus: it receives each request and sends each reply;
// every rank builds the participant from the same scene and takes part in
// every call (describe, receiveOverlapCloud, forward, adjoint, their batched
// forms, evaluate, finalize) in the same order with the same arguments,
// so that a participant's methods may be collective (a distributed solve).
// Rank 0's return values are the ones sent; the other ranks' are discarded.
//
// The SDK knows nothing of MPI: it only needs this interface. obm/mpi_ranks.hpp
// implements it on an MPI communicator for a participant built with MPI.
#include <string>
#include <vector>

#include "obm/participant.hpp"

namespace obm::sdk {

class Ranks {
 public:
  virtual ~Ranks() = default;
  virtual int rank() const = 0;
  virtual int size() const = 0;
  // Rank 0's `bytes` replace every other rank's (length included).
  virtual void broadcast(std::vector<unsigned char>& bytes) = 0;
  // Ends the whole job with `status`: for a rank that cannot go on while
  // the others wait in a collective call.
  [[noreturn]] virtual void abort(int status) = 0;
};

// participantMain() for a participant spread over `ranks`: the same command
// line on every rank (mpirun gives each the same argv); rank 0 serves the
// bus, the others follow it. With ranks.size() == 1 it is participantMain().
int participantMain(int argc, char** argv, const std::string& program_name,
                    const ParticipantFactory& factory, Ranks& ranks);

}  // namespace obm::sdk
