//! affkp-core's `.npy` reader: any bytes give an array whose element count
//! matches its shape, or a typed error, never a panic or an allocation
//! larger than the input.
#![no_main]

use affkp_core::{NpyData, parse_npy};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(npy) = parse_npy(data, std::path::Path::new("fuzz.npy")) {
        let n = match &npy.data {
            NpyData::F64(v) => v.len(),
            NpyData::F32(v) => v.len(),
            NpyData::U8(v) => v.len(),
            NpyData::Bool(v) => v.len(),
            NpyData::I32(v) => v.len(),
            NpyData::I64(v) => v.len(),
        };
        assert_eq!(n, npy.shape.iter().product::<usize>());
        assert!(n <= data.len(), "no element without its bytes");
        let _ = npy.to_f64();
        let _ = npy.to_i64();
    }
});
