# sweep_f32, the register tile's inner loop (matching_f32_tile).
# Extracted from liftfeat-core built like the counted binary (release, aarch64 generic target):
#   RUSTC=/usr/bin/rustc CARGO_TARGET_DIR=target-arm-core CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_RUSTFLAGS='-C target-feature=+crt-static' \
#     /usr/bin/cargo build --release -p liftfeat-core --features std --target aarch64-unknown-linux-gnu
#   aarch64-linux-gnu-objdump -d target-arm-core/aarch64-unknown-linux-gnu/release/deps/libliftfeat_core-*.rlib > d.txt
#   python3 -m tools.bench.arm_estimate --extract d.txt matching::dispatch::sweep_f32     # loop 14
# work: 64 MAC f32 (16 fmul.4s + 16 fadd.4s, not fused to fmla; 4 rows x 16 columns x one component)
# LLVM-MCA-BEGIN matching_f32_tile
.Lloop:
	ldp	q29, q28, [x8]
	subs	x11, x11, #0x1
	ldp	q30, q31, [x8, #-32]
	add	x8, x8, #0x40
	ld1r	{v9.4s}, [x12], #4
	ldr	s12, [x13, #256]
	ldr	s8, [x13, #512]
	fmul	v14.4s, v30.4s, v12.s[0]
	fmul	v15.4s, v31.4s, v12.s[0]
	fmul	v0.4s, v29.4s, v12.s[0]
	fmul	v10.4s, v9.4s, v30.4s
	fmul	v11.4s, v9.4s, v31.4s
	fmul	v13.4s, v9.4s, v29.4s
	fmul	v9.4s, v9.4s, v28.4s
	fmul	v12.4s, v28.4s, v12.s[0]
	fadd	v23.4s, v23.4s, v14.4s
	fadd	v22.4s, v22.4s, v15.4s
	fadd	v21.4s, v21.4s, v0.4s
	fadd	v27.4s, v27.4s, v10.4s
	ldr	s10, [x13, #768]
	fadd	v26.4s, v26.4s, v11.4s
	fmul	v11.4s, v30.4s, v8.s[0]
	fadd	v25.4s, v25.4s, v13.4s
	fmul	v13.4s, v31.4s, v8.s[0]
	fadd	v24.4s, v24.4s, v9.4s
	fmul	v9.4s, v29.4s, v8.s[0]
	fmul	v8.4s, v28.4s, v8.s[0]
	fmul	v30.4s, v30.4s, v10.s[0]
	fmul	v31.4s, v31.4s, v10.s[0]
	fmul	v29.4s, v29.4s, v10.s[0]
	fmul	v28.4s, v28.4s, v10.s[0]
	fadd	v20.4s, v20.4s, v12.4s
	mov	x13, x12
	fadd	v19.4s, v19.4s, v11.4s
	fadd	v18.4s, v18.4s, v13.4s
	fadd	v17.4s, v17.4s, v9.4s
	fadd	v16.4s, v16.4s, v8.4s
	fadd	v7.4s, v7.4s, v30.4s
	fadd	v6.4s, v6.4s, v31.4s
	fadd	v5.4s, v5.4s, v29.4s
	fadd	v4.4s, v4.4s, v28.4s
	b.ne	.Lloop
# LLVM-MCA-END
.Lout:

