//! Fuzzes the config loader: any text either loads (and then round-trips through TOML)
//! or is refused with a one-line error, never a panic.
#![no_main]

use immunooptidrone::run::RunConfig;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    match RunConfig::from_toml(text, None) {
        Ok(cfg) => {
            let back = RunConfig::from_toml(&cfg.to_toml(), None).expect("a loaded config re-loads");
            assert_eq!(back.to_toml(), cfg.to_toml());
            if let Ok(w) = cfg.weights() {
                let _ = w;
            }
        }
        Err(e) => assert!(!e.to_string().contains('\n')),
    }
});
