// The code version recorded with every run; alone in its file so a new commit recompiles only this.
#include "store/code_version.h"
#include "store/results_store.h"

namespace tp::store {

const char* code_version() {
  return TP_CODE_VERSION;
}

}  // namespace tp::store
