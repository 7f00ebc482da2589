//! `isdlab check DIR`: settles a result directory and verifies every file
//! of its set against the SHA-256 its manifest records.

use isdlab::files::verify;

use super::args::CheckArgs;
use super::failure::Failure;
use super::out::{outln, print_lines};

pub fn check(args: CheckArgs) -> Result<(), Failure> {
    let v = verify(&args.dir).map_err(|e| Failure {
        code: if e.is_bad_input() { 2 } else { 1 },
        message: e.to_string(),
    })?;
    match args.json {
        true => outln!("{}", v.to_json())?,
        false => print_lines(v.text_lines())?,
    }
    match v.failure() {
        None => Ok(()),
        Some(message) => Err(Failure::failed(message)),
    }
}
