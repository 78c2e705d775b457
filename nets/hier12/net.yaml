petrictl: 1
name: hier12
places:
  p1:
    name: orange at SN on the table under red
    state: {object: orange, at: SN, on: [], under: [red]}
  p2:
    name: red at SN on orange
    state: {object: red, at: SN, on: [orange], under: []}
  p3:
    name: blue at SF on the table under yellow
    state: {object: blue, at: SF, on: [], under: [yellow]}
  p4:
    name: yellow at SF on blue
    state: {object: yellow, at: SF, on: [blue], under: []}
  p5:
    name: purple at TX on the table
    state: {object: purple, at: TX, on: [], under: []}
  p6:
    name: cyan at TN on the table
    state: {object: cyan, at: TN, on: [], under: []}
  p7:
    name: magenta at TF on the table
    state: {object: magenta, at: TF, on: [], under: []}
  p8:
    name: grey at TY on the table
    state: {object: grey, at: TY, on: [], under: []}
  p9:
    name: lime at PN on the table
    state: {object: lime, at: PN, on: [], under: []}
  p10:
    name: teal at PF on the table
    state: {object: teal, at: PF, on: [], under: []}
  p11:
    name: brown at PX on the table
    state: {object: brown, at: PX, on: [], under: []}
  p12:
    name: navy at PY on the table
    state: {object: navy, at: PY, on: [], under: []}
  p13:
    name: red at SF on blue
    state: {object: red, at: SF, on: [blue], under: []}
  p14:
    name: yellow at SN on orange
    state: {object: yellow, at: SN, on: [orange], under: []}
  p15:
    name: orange at SN on the table under yellow
    state: {object: orange, at: SN, on: [], under: [yellow]}
  p16:
    name: blue at SF on the table under red
    state: {object: blue, at: SF, on: [], under: [red]}
  p17:
    name: purple at TC on the table under cyan
    state: {object: purple, at: TC, on: [], under: [cyan]}
  p18:
    name: cyan at TC on purple under magenta
    state: {object: cyan, at: TC, on: [purple], under: [magenta]}
  p19:
    name: magenta at TC on cyan under grey
    state: {object: magenta, at: TC, on: [cyan], under: [grey]}
  p20:
    name: grey at TC on magenta
    state: {object: grey, at: TC, on: [magenta], under: []}
  p21:
    name: lime at PCL on the table under brown
    state: {object: lime, at: PCL, on: [], under: [brown]}
  p22:
    name: teal at PCR on the table under brown
    state: {object: teal, at: PCR, on: [], under: [brown]}
  p23:
    name: brown at PC on lime and teal under navy
    state: {object: brown, at: PC, on: [lime, teal], under: [navy]}
  p24:
    name: navy at PC on brown
    state: {object: navy, at: PC, on: [brown], under: []}
transitions:
  swap:
    name: sub-task swap
    in: [p1, p2, p3, p4]
    out: [p13, p14, p15, p16]
    refine:
      net: sub/swap.yaml
      entry: {p1: p1, p2: p2, p3: p3, p4: p4}
      exit: {p15: p14, p16: p15, p18: p13, p19: p16}
  tower:
    name: sub-task tower
    in: [p5, p6, p7, p8]
    out: [p17, p18, p19, p20]
    refine:
      net: sub/tower.yaml
      entry: {p5: p5, p6: p6, p7: p7, p8: p8}
      exit: {p14: p17, p16: p18, p18: p19, p19: p20}
  pyramid:
    name: sub-task pyramid
    in: [p9, p10, p11, p12]
    out: [p21, p22, p23, p24]
    refine:
      net: sub/pyramid.yaml
      entry: {p9: p9, p10: p10, p11: p11, p12: p12}
      exit: {p15: p21, p16: p22, p18: p23, p19: p24}
markings: {initial: [p1, p2, p3, p4, p5, p6, p7, p8, p9, p10, p11, p12], goal: [p13, p14, p15, p16, p17,
    p18, p19, p20, p21, p22, p23, p24]}
