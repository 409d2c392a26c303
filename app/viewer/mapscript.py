"""What the map figure runs in the page: its inline handler (`MAP_SCRIPT`), and the style rule
that hides a widget the page's scripts write into (`hide_pick_css`: the map's pick input, each
page's tab report).

viser's HTML element does not run `<script>`, but it does run inline event handlers: the map's
shows the cell under the pointer and, on a click, writes the cell into the map's hidden "map
pick" text input the way typing would, so the browser sends it like any widget change.
"""

from __future__ import annotations

from .. import guarded_viser

#: The inline handler of the map area (mousemove, mouseleave, click): read-out under the
#: pointer, and a click written into the pick input ("cell <grid> <ix> <iy> <nonce>").
MAP_SCRIPT = (
    "var el=this,d=el._flaplab;"
    "if(!d){d=el._flaplab=JSON.parse(el.querySelector('.flaplab-map-data').textContent);"
    "d.v=d.q.map(function(q){var v=q[2];if(v.s!==undefined){var a=v.s.split(';');"
    "return function(k){return a[k]}}"
    "var b=atob(v.b),u=new Uint8Array(b.length),z={};for(var i=0;i<b.length;i++)"
    "u[i]=b.charCodeAt(i);var n=v.w==2?new Int16Array(u.buffer):new Int32Array(u.buffer);"
    "(v.z||[]).forEach(function(i){"
    "z[i]=1});return function(k){var x=n[k],t=String(Math.abs(x));while(t.length<=v.d)"
    "t='0'+t;return(x<0||z[k]?'-':'')+(v.d?t.slice(0,t.length-v.d)+'.'"
    "+t.slice(t.length-v.d):t)}})}"
    "var tip=el.querySelector('.flaplab-map-tip'),"
    "r=el.querySelector('img').getBoundingClientRect(),"
    "fx=(event.clientX-r.left)/r.width,fy=(event.clientY-r.top)/r.height;"
    "if(event.type=='mouseleave'||fx<0||fx>=1||fy<0||fy>=1){tip.style.display='none';return}"
    "var ix=Math.floor(fx*d.nx),row=Math.floor(fy*d.ny),iy=d.ny-1-row,k=row*d.nx+ix;"
    "if(event.type=='click'){var n=document.querySelector('label[for=\"'+d.pick+'\"]'),i=null;"
    "while(n&&!(i=n.querySelector('input')))n=n.parentElement;if(!i)return;"
    "Object.getOwnPropertyDescriptor(HTMLInputElement.prototype,'value').set.call(i,"
    "'cell '+d.grid+' '+ix+' '+iy+' '+Date.now());"
    "i.dispatchEvent(new Event('input',{bubbles:true}));return}"
    "var t=[d.xl+' '+d.x[ix],d.yl+' '+d.y[iy]],why=d.rn[d.r.charCodeAt(k)-48];"
    "if(why)t.push('rejected: '+why);"
    "else d.q.forEach(function(q,j){t.push(q[0]+' '+d.v[j](k)+q[1])});"
    "tip.textContent=t.join('\\n');tip.style.display='block';"
    "var px=event.clientX-r.left,py=event.clientY-r.top;"
    "tip.style.left=(px>r.width/2?px-tip.offsetWidth-12:px+12)+'px';"
    "tip.style.top=Math.max(0,py-tip.offsetHeight-8)+'px'"
)
guarded_viser.allow_page_handler(MAP_SCRIPT)   # the viewer page's policy allows it


def hide_pick_css(pick: str) -> str:
    """The style rule that hides the pick input's row (viser has no hidden-but-present
    widget: an invisible one is not in the page, and the map writes into it)."""
    return (f'div:has(> div.mantine-Flex-root > div > p > label[for="{pick}"])'
            "{display:none !important}")
