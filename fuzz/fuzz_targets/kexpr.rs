//! Fuzzes the K-expression reader: any text either parses (and then prints back to the
//! same chromosome and decodes) or is refused with an error, never a panic.
#![no_main]

use immunooptidrone::genome::karva::decode_gene;
use immunooptidrone::genome::kexpr::{format_alleles, parse_alleles, parse_chromosome};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(alleles) = parse_alleles(text) {
        assert_eq!(parse_alleles(&format_alleles(&alleles)).unwrap(), alleles);
        let _ = decode_gene(&alleles);
    }
    for head in [0, 1, 2, 5, 6, 33] {
        if let Ok(c) = parse_chromosome(text, head) {
            assert!(c.is_valid());
            assert_eq!(parse_chromosome(&c.to_string(), head).unwrap(), c);
            for g in c.genes() {
                decode_gene(g).unwrap();
            }
        }
    }
});
