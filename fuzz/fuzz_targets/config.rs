//! Fuzz the TOML parameter config parser: any input must give parameters or a
//! one-line error, never a panic; accepted parameters either validate or fail
//! with a one-line error too.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match hybridsim::models::parameters::parse_config(text) {
        Ok(p) => {
            if let Err(e) = p.validate() {
                assert!(!e.to_string().contains('\n'), "multi-line error: {e}");
            }
        }
        Err(e) => {
            let msg = e.to_string();
            assert!(!msg.is_empty() && !msg.contains('\n'), "bad error: {msg:?}");
        }
    }
});
