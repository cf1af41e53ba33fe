# sweep_i8, the register tile's inner loop (matching_i8_tile).
# Extracted from liftfeat-core built like the counted binary (release, aarch64 generic target):
#   RUSTC=/usr/bin/rustc CARGO_TARGET_DIR=target-arm-core CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_RUSTFLAGS='-C target-feature=+crt-static' \
#     /usr/bin/cargo build --release -p liftfeat-core --features std --target aarch64-unknown-linux-gnu
#   aarch64-linux-gnu-objdump -d target-arm-core/aarch64-unknown-linux-gnu/release/deps/libliftfeat_core-*.rlib > d.txt
#   python3 -m tools.bench.arm_estimate --extract d.txt matching::dispatch::sweep_i8     # loop 33
# work: 128 MAC int16xint16->i32 (16 mla.4s + 16 smlal.4h; 4 rows x 16 columns x two components)
# LLVM-MCA-BEGIN matching_i8_tile
.Lloop:
	cbz	x12, .Lout
	ldr	w13, [x8]
	ldp	q30, q28, [x11]
	ldp	q10, q31, [x11, #-32]
	adds	x12, x12, #0x1
	asr	w2, w13, #16
	dup	v11.4h, w13
	ldr	w13, [x8, #256]
	sshr	v29.4s, v28.4s, #16
	sshr	v8.4s, v30.4s, #16
	shl	v28.4s, v28.4s, #16
	shl	v12.4s, v10.4s, #16
	sshr	v9.4s, v31.4s, #16
	sshr	v10.4s, v10.4s, #16
	dup	v13.4s, w2
	shl	v30.4s, v30.4s, #16
	shl	v14.4s, v31.4s, #16
	ldr	w2, [x8, #512]
	ldr	w7, [x8, #768]
	shrn	v28.4h, v28.4s, #16
	shrn	v31.4h, v12.4s, #16
	asr	w6, w13, #16
	add	x11, x11, #0x40
	mla	v27.4s, v10.4s, v13.4s
	mla	v26.4s, v9.4s, v13.4s
	mla	v25.4s, v8.4s, v13.4s
	mla	v24.4s, v29.4s, v13.4s
	shrn	v30.4h, v30.4s, #16
	shrn	v12.4h, v14.4s, #16
	asr	w19, w2, #16
	dup	v13.4h, w13
	asr	w13, w7, #16
	dup	v14.4s, w6
	add	x8, x8, #0x4
	dup	v15.4s, w19
	smlal	v27.4s, v31.4h, v11.4h
	smlal	v26.4s, v12.4h, v11.4h
	smlal	v25.4s, v30.4h, v11.4h
	smlal	v24.4s, v28.4h, v11.4h
	dup	v11.4s, w13
	mla	v23.4s, v10.4s, v14.4s
	mla	v22.4s, v9.4s, v14.4s
	mla	v21.4s, v8.4s, v14.4s
	mla	v20.4s, v29.4s, v14.4s
	dup	v14.4h, w2
	mla	v19.4s, v10.4s, v15.4s
	mla	v18.4s, v9.4s, v15.4s
	mla	v17.4s, v8.4s, v15.4s
	mla	v16.4s, v29.4s, v15.4s
	mla	v7.4s, v10.4s, v11.4s
	dup	v10.4h, w7
	mla	v6.4s, v9.4s, v11.4s
	mla	v5.4s, v8.4s, v11.4s
	mla	v4.4s, v29.4s, v11.4s
	smlal	v23.4s, v31.4h, v13.4h
	smlal	v22.4s, v12.4h, v13.4h
	smlal	v21.4s, v30.4h, v13.4h
	smlal	v20.4s, v28.4h, v13.4h
	smlal	v19.4s, v31.4h, v14.4h
	smlal	v18.4s, v12.4h, v14.4h
	smlal	v17.4s, v30.4h, v14.4h
	smlal	v16.4s, v28.4h, v14.4h
	smlal	v7.4s, v31.4h, v10.4h
	smlal	v6.4s, v12.4h, v10.4h
	smlal	v5.4s, v30.4h, v10.4h
	smlal	v4.4s, v28.4h, v10.4h
	b.cc	.Lloop
# LLVM-MCA-END
.Lout:

