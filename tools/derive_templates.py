#!/usr/bin/python3
"""Derivation of hexmesh's 3-refinement transition templates (core/transition_templates.h).

Writes core/transition_template_tables.inc: `./tools/derive_templates.py > core/transition_template_tables.inc`
(with --scan it prints the quality scan used to pick the free node heights instead).

Coordinates are in cell units [0,1]^3; the tables store them times 27. Marks on corners:
  vertex template: corner 0 marked; edge template: corners 0,1 (edge along x at y=z=0);
  face template: corners 0..3 (face z=0).
Face patterns shared by all templates (so neighbours conform):
  P1 (one marked corner): the corner square of side 1/3 and two quads meeting on the diagonal.
  P2 (marked edge): a row of three 1/3 squares along the edge, then the 2D 3-to-1 transition
     whose two inner nodes sit at height h_c = 1/3 + (2/9) h above the edge.
  P4: 3 x 3 squares.
The face template's upper block (3 x 3 quads below, one above, P2's transition on each side)
comes from its sheet structure: on each side the 2D transition has three chords (a U-turn,
bottom-middle to top, side to side); around the block they close into five sheets (two
troughs, two vertical sheets, one belt) with 13 triple points = 13 hexes, listed in t4().
"""
import numpy as np, itertools
FR=[(1,3,4),(2,0,5),(3,1,6),(0,2,7),(7,5,0),(4,6,1),(5,7,2),(6,4,3)]
def sj(P):
    P=np.array(P,float); m=9
    for c,(a,b,d) in enumerate(FR):
        e=[P[a]-P[c],P[b]-P[c],P[d]-P[c]]
        e=[x/np.linalg.norm(x) for x in e]
        m=min(m,np.linalg.det(np.array(e)))
    return m
def cube(x0,x1,y0,y1,z0,z1):
    return [(x0,y0,z0),(x1,y0,z0),(x1,y1,z0),(x0,y1,z0),(x0,y0,z1),(x1,y0,z1),(x1,y1,z1),(x0,y1,z1)]
def t1():
    a=1/3
    H=[cube(0,a,0,a,0,a)]
    H.append([(a,0,0),(1,0,0),(1,1,0),(a,a,0),(a,0,a),(1,0,1),(1,1,1),(a,a,a)])
    H.append([(0,a,0),(a,a,0),(1,1,0),(0,1,0),(0,a,a),(a,a,a),(1,1,1),(0,1,1)])
    H.append([(0,0,a),(a,0,a),(a,a,a),(0,a,a),(0,0,1),(1,0,1),(1,1,1),(0,1,1)])
    return H
def t2(h):
    a=1/3; vh=h/3
    H=[cube(i/3,(i+1)/3,0,a,0,a) for i in range(3)]
    Q=[[(0,0),(a,0),(a,vh),(0,1)],[(a,0),(2*a,0),(2*a,vh),(a,vh)],[(2*a,0),(1,0),(1,1),(2*a,vh)],[(a,vh),(2*a,vh),(1,1),(0,1)]]
    def bil(C,u,v):
        C=np.array(C,float); return (1-u)*(1-v)*C[0]+u*(1-v)*C[1]+u*v*C[2]+(1-u)*v*C[3]
    B=[(0,a),(a,a),(1,1),(0,1)]; A=[(a,0),(a,a),(1,1),(1,0)]
    for R in (A,B):
        for q in Q:
            hx=[]
            for u in (0,1):
                for (x,v) in q:
                    y,z=bil(R,u,v); hx.append((x,y,z))
            H.append(hx)
    return H
def t4(h,zc,d=0.0):
    def m(p): x,y,z=p; return (x/3,y/3,1/3+2/9*z)
    b=lambda i,j:(i,j,0)
    t={(0,0):(0,0,3),(3,0):(3,0,3),(3,3):(3,3,3),(0,3):(0,3,3)}
    sy0=lambda i:(i,0,h); sy3=lambda i:(i,3,h); sx0=lambda j:(0,j,h); sx3=lambda j:(3,j,h)
    def c(i,j): return (i+(d if i==2 else -d), j+(d if j==2 else -d), zc)
    U=[]
    U.append([b(1,1),b(2,1),b(2,2),b(1,2),c(1,1),c(2,1),c(2,2),c(1,2)])
    U.append([b(1,0),b(2,0),b(2,1),b(1,1),sy0(1),sy0(2),c(2,1),c(1,1)])
    U.append([b(1,2),b(2,2),b(2,3),b(1,3),c(1,2),c(2,2),sy3(2),sy3(1)])
    U.append([b(0,1),b(1,1),b(1,2),b(0,2),sx0(1),c(1,1),c(1,2),sx0(2)])
    U.append([b(2,1),b(3,1),b(3,2),b(2,2),c(2,1),sx3(1),sx3(2),c(2,2)])
    U.append([b(0,0),b(1,0),b(1,1),b(0,1),t[0,0],sy0(1),c(1,1),sx0(1)])
    U.append([b(2,0),b(3,0),b(3,1),b(2,1),sy0(2),t[3,0],sx3(1),c(2,1)])
    U.append([b(2,2),b(3,2),b(3,3),b(2,3),c(2,2),sx3(2),t[3,3],sy3(2)])
    U.append([b(0,2),b(1,2),b(1,3),b(0,3),sx0(2),c(1,2),sy3(1),t[0,3]])
    U.append([c(1,1),c(2,1),c(2,2),c(1,2),sy0(1),sy0(2),sy3(2),sy3(1)])
    U.append([sy0(1),sy0(2),sy3(2),sy3(1),t[0,0],t[3,0],t[3,3],t[0,3]])
    U.append([sx0(1),c(1,1),c(1,2),sx0(2),t[0,0],sy0(1),sy3(1),t[0,3]])
    U.append([c(2,1),sx3(1),sx3(2),c(2,2),sy0(2),t[3,0],t[3,3],sy3(2)])
    H=[cube(i/3,(i+1)/3,j/3,(j+1)/3,0,1/3) for i in range(3) for j in range(3)]
    H+= [[m(p) for p in hx] for hx in U]
    return H
def vol(P):
    P=np.array(P,float); g=[0.5-0.5/np.sqrt(3),0.5+0.5/np.sqrt(3)]; V=0
    for u in g:
        for v in g:
            for w in g:
                dx=-(1-v)*(1-w)*P[0]+(1-v)*(1-w)*P[1]+v*(1-w)*P[2]-v*(1-w)*P[3]-(1-v)*w*P[4]+(1-v)*w*P[5]+v*w*P[6]-v*w*P[7]
                dy=-(1-u)*(1-w)*P[0]-u*(1-w)*P[1]+u*(1-w)*P[2]+(1-u)*(1-w)*P[3]-(1-u)*w*P[4]-u*w*P[5]+u*w*P[6]+(1-u)*w*P[7]
                dz=-(1-u)*(1-v)*P[0]-u*(1-v)*P[1]-u*v*P[2]-(1-u)*v*P[3]+(1-u)*(1-v)*P[4]+u*(1-v)*P[5]+u*v*P[6]+(1-u)*v*P[7]
                V+=np.linalg.det(np.array([dx,dy,dz]))/8
    return V
def orient(H):
    out=[]
    for hx in H:
        if vol(hx)<0: hx=hx[4:]+hx[:4]
        out.append(hx)
    return out

H_SIDE = 11 / 6   # side-node height in the face template's upper-block units (0..3)
Z_INNER = 2 / 3   # height of the four inner nodes there


def emit(name, H):
    H = orient(H)
    assert abs(sum(vol(x) for x in H) - 1) < 1e-12
    print('// %s: %d hexes, min scaled Jacobian %.4f' % (name, len(H), min(sj(x) for x in H)))
    print('constexpr LocalHex k%s[] = {' % name)
    for hx in H:
        pts = []
        for p in hx:
            q = [round(c * 27) for c in p]
            assert all(abs(c * 27 - r) < 1e-9 for c, r in zip(p, q)), p
            pts.append('{%d, %d, %d}' % tuple(q))
        print('    {{{' + ', '.join(pts) + '}}},')
    print('};')


if __name__ == "__main__":
    import sys
    if "--scan" in sys.argv:
        for h in [k / 6 for k in range(1, 18)]:
            e = min(sj(x) for x in orient(t2(h)))
            f = max(min(sj(x) for x in t4(h, zc)) for zc in [k / 6 for k in range(1, 18)])
            print("h=%.3f edge=%.4f face(best inner height)=%.4f" % (h, e, f))
    else:
        print("// Generated by tools/derive_templates.py; do not edit by hand.")
        emit('Vertex', t1())
        emit('Edge', t2(H_SIDE))
        emit('Face', t4(H_SIDE, Z_INNER, 0))
