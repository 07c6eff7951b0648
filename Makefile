# The README's two commands. Each does its own set-up (the ONNX Runtime library, the demo
# recording); nothing needs installing by hand beyond Rust and Python 3 with pip.
.PHONY: demo test bench

# The main job: the daemon on a generated demo recording, detections printed as they arrive.
demo:
	scripts/demo.sh

# The whole test suite, against the real ONNX Runtime library; the independent clients of the
# Foxglove, MCAP and dashboard tests (Chromium, npm and pip packages) installed first, once.
test:
	scripts/test-deps.sh
	ORT_DYLIB_PATH="$$(scripts/fetch-ort.sh)" cargo test --all-targets

bench:
	ORT_DYLIB_PATH="$$(scripts/fetch-ort.sh)" cargo bench
