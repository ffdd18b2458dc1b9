/* nl_status.c - messages for the NL_E* status codes (static strings). */
#include "nl.h"

const char *nl_strerror(int status)
{
    switch (status) {
    case NL_OK:
        return "success";
    case NL_EINVAL:
        return "invalid argument or parameter out of range (or policy data "
               "whose contents are inconsistent although its CRC matches): "
               "check the values against nl.h, or re-save the policy with "
               "this version of needsbot";
    case NL_ESPACE:
        return "memory block too small: allocate at least nl_agent_size() / "
               "nl_ql_size() bytes for these parameters";
    case NL_EIO:
        return "file could not be opened, read, written or synced: check the "
               "path, its directory, permissions and free disk space";
    case NL_ETRUNC:
        return "policy file is truncated (ends before its declared length): "
               "the save was interrupted or the copy is incomplete; use the "
               ".bak file or copy the policy again";
    case NL_ECRC:
        return "policy file is corrupt (CRC-32 mismatch): the data was "
               "damaged; use the .bak file or copy the policy again";
    case NL_EVERSION:
        return "policy file has a format version this build cannot read: "
               "load it with the needsbot version that wrote it, or retrain";
    case NL_EMAGIC:
        return "not a needsbot policy file (wrong magic number): check that "
               "the path names a policy saved by nl_policy_save";
    case NL_ECAPACITY:
        return "policy needs a larger memory block than was offered: size "
               "the block with nl_policy_file_info() (info.agent_size)";
    case NL_EKIND:
        return "policy holds another kind of agent than requested (needs "
               "learning vs Q-learning): load it with the matching agent type";
    case NL_ESTATE:
        return "call out of order: begin an episode (nl_begin_episode / "
               "nl_ql_begin_episode) before acting or ending it";
    default:
        return "unknown needsbot status code: not returned by this library";
    }
}
