# The paper's two Mamdani controllers (section 3.2, Tables 1 and 2).
# The paper gives universes, set names and rule tables but no membership-function
# parameters. Chosen here (docs/model.md, "Membership functions"):
#   - Gaussian sets with evenly spaced centres; sigma = spacing / (2*sqrt(2 ln 2)), so
#     neighbouring sets cross at membership 0.5;
#   - theta is an angle: eight sets every pi/4 on the circle, Z at 0, NH at +-pi,
#     membership by wrapped angular distance (period 2*pi).
# Table 1 is printed with row "FD" and cell "LA"; the text calls them "BD" and "BA":
# both spellings are accepted (aliases).
resolution: 1001
# exact: the controllers evaluated per obstacle and step; table: bilinear interpolation in a
# table of exact values with table_size nodes per input (docs/model.md, "Lookup tables")
evaluation: exact
table_size: [513, 513]
eta:
  inputs:
    - name: d
      universe: [0.0, 2.0]
      sets:
        - {name: ZD, mf: gauss, mean: 0.0, sigma: 0.283107266762673}
        - {name: SD, mf: gauss, mean: 0.6666666666666666, sigma: 0.283107266762673}
        - {name: MD, mf: gauss, mean: 1.3333333333333333, sigma: 0.283107266762673}
        - {name: FD, mf: gauss, mean: 2.0, sigma: 0.283107266762673, aliases: [BD]}
    - &theta
      name: theta
      universe: [-3.141592653589793, 3.141592653589793]
      period: 6.283185307179586
      sets:
        - {name: NH, mf: gauss, mean: -3.141592653589793, sigma: 0.3335278910398123}
        - {name: NB, mf: gauss, mean: -2.356194490192345, sigma: 0.3335278910398123}
        - {name: NM, mf: gauss, mean: -1.5707963267948966, sigma: 0.3335278910398123}
        - {name: NS, mf: gauss, mean: -0.7853981633974483, sigma: 0.3335278910398123}
        - {name: Z, mf: gauss, mean: 0.0, sigma: 0.3335278910398123}
        - {name: PS, mf: gauss, mean: 0.7853981633974483, sigma: 0.3335278910398123}
        - {name: PM, mf: gauss, mean: 1.5707963267948966, sigma: 0.3335278910398123}
        - {name: PB, mf: gauss, mean: 2.356194490192345, sigma: 0.3335278910398123}
  output: &gain
    name: eta
    universe: [1.0, 100.0]
    sets:
      - {name: NA, mf: gauss, mean: 1.0, sigma: 14.013809704752315}
      - {name: SA, mf: gauss, mean: 34.0, sigma: 14.013809704752315}
      - {name: MA, mf: gauss, mean: 67.0, sigma: 14.013809704752315}
      - {name: LA, mf: gauss, mean: 100.0, sigma: 14.013809704752315, aliases: [BA]}
  rules:  # Table 1: rows d (ZD SD MD FD), columns theta (NH NB NM NS Z PS PM PB)
    - [NA, SA, SA, MA, LA, NA, SA, SA]
    - [NA, NA, NA, SA, LA, MA, SA, NA]
    - [NA, NA, NA, SA, MA, SA, NA, NA]
    - [NA, NA, SA, SA, SA, SA, NA, NA]
k_v_rep:
  inputs:
    - name: dv
      universe: [-1.0, 1.0]
      sets:
        - {name: NBV, mf: gauss, mean: -1.0, sigma: 0.1415536333813365}
        - {name: NMV, mf: gauss, mean: -0.6666666666666666, sigma: 0.1415536333813365}
        - {name: NSV, mf: gauss, mean: -0.3333333333333333, sigma: 0.1415536333813365}
        - {name: ZV, mf: gauss, mean: 0.0, sigma: 0.1415536333813365}
        - {name: PSV, mf: gauss, mean: 0.3333333333333333, sigma: 0.1415536333813365}
        - {name: PMV, mf: gauss, mean: 0.6666666666666666, sigma: 0.1415536333813365}
        - {name: PBV, mf: gauss, mean: 1.0, sigma: 0.1415536333813365}
    - *theta
  output:
    <<: *gain
    name: k_v_rep
  rules:  # Table 2: rows dV (NBV..PBV), columns theta (NH NB NM NS Z PS PM PB)
    - [LA, MA, SA, NA, NA, NA, SA, MA]
    - [MA, SA, NA, NA, NA, NA, SA, SA]
    - [SA, NA, NA, NA, NA, NA, NA, NA]
    - [NA, NA, NA, NA, NA, NA, NA, NA]
    - [NA, NA, NA, SA, SA, SA, NA, NA]
    - [NA, NA, NA, SA, MA, SA, NA, NA]
    - [NA, NA, NA, MA, LA, MA, NA, NA]
