//! `isdlab check DIR`: settles a result directory and verifies every file
//! of its set against the SHA-256 its manifest records.

use isdlab::files::verify;

use super::args::CheckArgs;
use super::failure::Failure;
use super::out::outln;

pub fn check(args: CheckArgs) -> Result<(), Failure> {
    let v = verify(&args.dir).map_err(|e| Failure {
        code: if e.is_bad_input() { 2 } else { 1 },
        message: e.to_string(),
    })?;
    if args.json {
        outln!("{}", v.to_json())?;
    } else {
        for line in v.text_lines() {
            outln!("{line}")?;
        }
    }
    match v.failure() {
        None => Ok(()),
        Some(message) => Err(Failure { code: 1, message }),
    }
}
