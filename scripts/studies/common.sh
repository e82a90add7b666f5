# Sourced by the study drivers of scripts/studies/: the repository root, the
# one way to find the build, the programs, and the flag helpers.
#   root    the repository
#   build   $OBM_BUILD_DIR when it is set, else $root/build (as scripts/build.sh
#           and scripts/obm; obm_study.build_dir() in Python)
#   obm, mpirun_private, studies, python
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
build=${OBM_BUILD_DIR:-$root/build}
obm=$root/scripts/obm
mpirun_private=$root/scripts/mpirun-private
studies=$root/scripts/studies
python=/usr/bin/python3
study=$(basename "$0")

# study_help: the driver's header comment (from line 2 to the first line that
# is not a comment), without the leading "# ".
study_help() { awk 'NR > 1 && !/^#/ {exit} NR > 1 {sub(/^# ?/, ""); print}' "$0"; }

# study_deprecated MESSAGE: one line on stderr for an old way of calling.
study_deprecated() { echo "$study: deprecated: $*" >&2; }

# study_usage_error MESSAGE: exit 2 with the message and where the help is.
study_usage_error() { echo "$study: $* (see $study --help)" >&2; exit 2; }

# study_program NAME: the path of a program of the build tree (build/NAME/NAME); exit 2 if it is not built.
study_program() {
  local path=$build/$1/$1
  [[ -x $path ]] || { echo "$study: $path is not built (scripts/build.sh; or set OBM_BUILD_DIR)" >&2; exit 2; }
  echo "$path"
}

# study_positional_out ARG: the old positional OUT (deprecated); a second
# positional argument is a usage error.
study_positional_out() {
  [[ -z ${out:-} ]] || study_usage_error "unexpected argument $1"
  study_deprecated "the positional OUT; use --out $1"
  out=$1
}

# study_parse_options "NAME=VARIABLE ..." POSITIONAL ARGS...: a driver's flags.
# Each --NAME VALUE sets VARIABLE, -h/--help prints the help, any other
# option is a usage error, and each positional argument goes to the function
# POSITIONAL (the old calling forms).
study_parse_options() {
  local spec=$1 positional=$2 pair variable
  shift 2
  while (( $# )); do
    case $1 in
      -h|--help) study_help; exit 0 ;;
      --*)
        variable=""
        for pair in $spec; do [[ ${pair%%=*} == "${1#--}" ]] && variable=${pair#*=}; done
        [[ -n $variable ]] || study_usage_error "unknown option $1"
        (( $# >= 2 )) || study_usage_error "$1 needs a value"
        printf -v "$variable" '%s' "$2"
        shift 2 ;;
      -*) study_usage_error "unknown option $1" ;;
      *) "$positional" "$1"; shift ;;
    esac
  done
}
