//! Any bytes into the mission decoder, as `POST /v1/jobs` runs it: JSON into a
//! `CreateJobRequest`, then validation and the work limits. An error is fine, a panic is a bug.
#![no_main]

use gaswarm::wire::{CreateJobRequest, Limits};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(request) = gaswarm::http::error::decode_json::<CreateJobRequest>(data) else {
        return;
    };
    if let Ok(input) = request.to_input() {
        let _ = Limits::default().check(&input);
        let stored = serde_json::to_string(&request).expect("a request serialises");
        let back: CreateJobRequest = serde_json::from_str(&stored).expect("it reads back");
        assert_eq!(back, request);
    }
});
