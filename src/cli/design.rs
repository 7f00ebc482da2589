//! `isdlab design DIR`: the designs of a result directory, one of them in
//! full, and its design file.

use super::out::{out, outln};
use isdlab::report::design::{front_json, ResultDir};

use super::args::DesignArgs;
use super::failure::Failure;

pub fn design(args: DesignArgs) -> Result<(), Failure> {
    let dir = ResultDir::open(&args.dir).map_err(Failure::input)?;
    let picked = match (&args.id, args.knee) {
        (Some(id), _) => Some(dir.find(id).map_err(Failure::input)?),
        (None, true) => Some(dir.knee().map_err(Failure::input)?),
        (None, false) => None,
    };
    let Some(d) = picked else {
        if args.out.is_some() {
            return Err(Failure::input(
                "--out writes one design: give --id ID or --knee",
            ));
        }
        let (front, knee) = dir.front().map_err(Failure::input)?;
        // Only the form asked for is built.
        return match args.json {
            true => outln!("{}", front_json(&args.dir, dir.kind, &front, knee)),
            false => out!("{}", dir.listing(&front, knee)),
        };
    };
    if let Some(out) = &args.out {
        let text = d.to_toml()?;
        isdlab::files::write_atomic(out, text.as_bytes())
            .map_err(|e| Failure::failed(format!("writing {}: {e}", out.display())))?;
    }
    if args.json {
        outln!("{}", d.to_json())?;
    } else {
        out!("{}", d.table())?;
        match &args.out {
            Some(out) => outln!(
                "wrote {}; re-run it: isdlab simulate --design {}",
                out.display(),
                out.display()
            )?,
            None => outln!(
                "write it as a design file: isdlab design {} --id {} --out FILE.toml",
                args.dir.display(),
                d.id
            )?,
        }
    }
    Ok(())
}
